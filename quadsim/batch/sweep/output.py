"""What a sweep writes: rows.csv row by row (its checkpoint), then summary.json, summary.csv and rows.parquet."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from quadsim.batch.sweep.plan import parameter_columns
from quadsim.batch.sweep.spec import SweepSpec
from quadsim.sim.status import Status

METRIC_COLUMNS = ["status", "reason", "rmse_position", "max_position_error", "final_position_error", "max_tilt_deg",
                  "saturation_fraction", "energy_J", "mpc_fallbacks", "flight_wall_s", "row_end"]
"""``row_end`` is always 1: a line torn by a killed process lacks it, and is dropped on resume."""


def row_columns(spec: SweepSpec) -> list[str]:
    return ["sample", "controller"] + parameter_columns(spec) + METRIC_COLUMNS


class RowLog:
    """``rows.csv`` in the output folder, appended row by row (the sweep's checkpoint)."""

    def __init__(self, path: Path, columns: list[str]):
        self.path, self.columns = path, columns

    def read(self) -> list[dict[str, str]]:
        """The complete rows already there (a torn last line, from a killed process, is dropped)."""
        if not self.path.exists():
            return []
        with self.path.open(newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
        return [r for r in rows if r.get("row_end") == "1"]

    def start(self, keep: list[dict[str, str]]) -> None:
        """Begin the file with its header and the rows kept (rewritten, so a torn line is gone), renamed into place
        whole: a stop meanwhile leaves the file as it was, never empty."""
        from quadsim.outputs.artifacts import atomic_write

        def write(tmp: Path) -> None:
            with tmp.open("w", newline="", encoding="utf-8") as f:
                writer = csv.DictWriter(f, fieldnames=self.columns)
                writer.writeheader()
                writer.writerows(keep)

        atomic_write(self.path, write)

    def append(self, row: dict[str, Any]) -> None:
        with self.path.open("a", newline="", encoding="utf-8") as f:
            csv.DictWriter(f, fieldnames=self.columns).writerow({k: _cell(row.get(k)) for k in self.columns})
            f.flush()


def _cell(value: Any) -> Any:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    return value


FAILURES = (*(s.value for s in Status if s.failed), "error")
"""How a sweep's row fails: a flight's failed statuses (``Status.failed``), or an error without a flight."""


def summarize(rows: list[dict[str, Any]], controllers: list[str]) -> list[dict[str, Any]]:
    """Per controller: runs, success rate (completed), RMSE median and 95th percentile, worst case."""
    out = []
    for name in controllers:
        mine = [r for r in rows if r["controller"] == name]
        completed = [r for r in mine if r["status"] == Status.COMPLETED]
        rmse = np.array([float(r["rmse_position"]) for r in completed if r.get("rmse_position") not in (None, "")])
        failures = {s: sum(r["status"] == s for r in mine) for s in FAILURES}
        out.append({
            "controller": name, "runs": len(mine),
            "success_rate": len(completed) / len(mine) if mine else float("nan"),
            "rmse_median_m": float(np.median(rmse)) if rmse.size else float("nan"),
            "rmse_p95_m": float(np.percentile(rmse, 95)) if rmse.size else float("nan"),
            "rmse_worst_m": float(rmse.max()) if rmse.size else float("nan"),
            **{f"{k}": v for k, v in failures.items()},
        })
    return out


def summary_table(summary: list[dict[str, Any]]) -> str:
    from quadsim.outputs.report import text_table

    head = ["controller", "runs", "success", "RMSE median [m]", "RMSE p95 [m]", "worst [m]", *FAILURES]

    def fmt(v: float) -> str:
        return "-" if v != v else f"{v:.3g}"

    body = [[s["controller"], str(s["runs"]), f"{100 * s['success_rate']:.0f}%", fmt(s["rmse_median_m"]),
             fmt(s["rmse_p95_m"]), fmt(s["rmse_worst_m"]), *(str(s[f]) for f in FAILURES)] for s in summary]
    return text_table(head, body)


def typed_row(row: dict[str, Any], spec: SweepSpec) -> dict[str, Any]:
    """A row with numbers as numbers (rows read back from the CSV are strings)."""
    out = dict(row)
    out["sample"] = int(row["sample"])
    for key in parameter_columns(spec) + METRIC_COLUMNS:
        if key in ("status", "reason"):
            continue
        value = row.get(key)
        out[key] = float(value) if value not in (None, "") else float("nan")
    return out


def write_tables(out_dir: Path, rows: list[dict[str, Any]], summary: list[dict[str, Any]],
                  columns: list[str]) -> list[Path]:
    """summary.csv always; rows.parquet where pyarrow is installed (it comes with rerun-sdk)."""
    from quadsim.outputs.artifacts import atomic_write

    def write_summary(tmp: Path) -> None:
        with tmp.open("w", newline="", encoding="utf-8") as f:
            writer = csv.DictWriter(f, fieldnames=list(summary[0]) if summary else ["controller"])
            writer.writeheader()
            writer.writerows(summary)

    files = [atomic_write(out_dir / "summary.csv", write_summary)]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return files
    table = pa.table({c: [r.get(c) for r in rows] for c in columns if c != "row_end"})
    files.append(atomic_write(out_dir / "rows.parquet", lambda tmp: pq.write_table(table, tmp)))
    return files

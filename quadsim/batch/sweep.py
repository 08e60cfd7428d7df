"""Robustness sweeps: one scenario, several controllers, many draws of the model mismatch.

A sweep file (TOML, see the README's "Sweeps") names a scenario, the controllers, how many samples, and the
distributions of the parameters that vary. Sample i's parameters are drawn from a generator seeded with
(sweep seed, i), and its flight's noise seed is derived from the same pair, so a sample is the same whatever the
number of workers or the order in which they finish; every controller flies the same samples.

Rows (one per sample and controller) are appended to ``rows.csv`` as they arrive, which is also the checkpoint:
an interrupted sweep keeps them, and ``--resume`` flies only what is missing.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from quadsim.errors import UserError
from quadsim.resources import scenarios_dir
from quadsim.scenario import PlantKind, Scenario, load_scenario, resolve_scenario
from quadsim.validation import MAX_NAME_LENGTH, describe_error, did_you_mean, read_toml, resolve_named_file

VARIABLE = {
    "plant.mass_scale": 1, "plant.inertia_scale": 1, "plant.thrust_scale": 1, "plant.motor_tau": 1,
    "wind.force": 3, "wind.velocity": 3,
    "aero.c_D": 3, "aero.k_d": 1, "aero.k_z": 1, "aero.k_h": 1, "aero.k_flap": 1,
    "noise.position": 1, "noise.velocity": 1, "noise.attitude": 1, "noise.rate": 1,
    "initial.position_offset": 3, "initial.velocity": 3, "initial.attitude_offset": 3,
}
"""The scenario keys a sweep may vary, and how many numbers each holds."""
UNITS = {
    "plant.mass_scale": "x nominal", "plant.inertia_scale": "x nominal", "plant.thrust_scale": "x nominal",
    "plant.motor_tau": "s", "wind.force": "N", "wind.velocity": "m/s",
    "aero.c_D": "N/(m/s)^2", "aero.k_d": "N/(rad/s m/s)", "aero.k_z": "N/(rad/s m/s)", "aero.k_h": "N/(m/s)^2",
    "aero.k_flap": "N m/(rad/s m/s)",
    "noise.position": "m", "noise.velocity": "m/s", "noise.attitude": "rad", "noise.rate": "rad/s",
    "initial.position_offset": "m", "initial.velocity": "m/s", "initial.attitude_offset": "rad",
}
"""The unit of each parameter a sweep may vary (for plots and tables)."""
COMPONENTS = ("x", "y", "z")

Bound = float | Annotated[list[float], Field(min_length=3, max_length=3)]


class Distribution(BaseModel):
    """How one parameter varies: ``uniform`` (low, high), ``normal`` (mean, std), or a ``grid``.

    A grid takes ``values`` (a list) or ``low``, ``high`` and ``count`` (evenly spaced, ends included). For a
    vector parameter a bound may be one number (every component) or three.
    """

    model_config = ConfigDict(strict=True, extra="forbid", frozen=True, allow_inf_nan=False)
    distribution: Literal["uniform", "normal", "grid"]
    low: Bound | None = None
    high: Bound | None = None
    mean: Bound | None = None
    std: Bound | None = None
    count: Annotated[int, Field(ge=1, le=10000)] | None = None
    values: Annotated[list[Bound], Field(min_length=1)] | None = None

    @model_validator(mode="after")
    def _complete(self) -> Distribution:
        need = {"uniform": ("low", "high"), "normal": ("mean", "std"),
                "grid": ("values",) if self.values is not None else ("low", "high", "count")}[self.distribution]
        missing = [k for k in need if getattr(self, k) is None]
        if missing:
            raise ValueError(f"a {self.distribution} distribution needs {' and '.join(missing)}")
        if self.std is not None and min(np.atleast_1d(self.std)) < 0.0:
            raise ValueError(f"std: a standard deviation is >= 0, got {self.std}")
        if self.low is not None and self.high is not None and np.any(np.asarray(self.low) > np.asarray(self.high)):
            raise ValueError(f"low {self.low} is above high {self.high}")
        return self

    def sizes(self) -> int:
        """How many values a grid has (1 for a random distribution: it is drawn per sample)."""
        if self.distribution != "grid":
            return 1
        return len(self.values) if self.values is not None else int(self.count)

    def extremes(self, size: int) -> list[tuple[str, np.ndarray]]:
        """(key, value) of the values the distribution reaches furthest (its bounds, its mean, a grid's smallest
        and largest per component), to check against what a scenario allows before anything runs."""
        if self.distribution == "normal":
            return [("mean", _vector(self.mean, size))]
        if self.values is not None:
            values = np.array([_vector(v, size) for v in self.values])
            return [("values", values.min(axis=0)), ("values", values.max(axis=0))]
        return [("low", _vector(self.low, size)), ("high", _vector(self.high, size))]


class SweepSpec(BaseModel):
    """A whole sweep file."""

    model_config = ConfigDict(strict=True, extra="forbid", frozen=True, allow_inf_nan=False)
    name: Annotated[str, Field(min_length=1, max_length=MAX_NAME_LENGTH, pattern=r"^[^\x00-\x1f\x7f]*$")] | None = None
    """the sweep's name in tables and its default folder (one line, at most 100 characters)"""
    scenario: str
    """a shipped scenario's name, or a path relative to the sweep file"""
    controllers: Annotated[list[str], Field(min_length=1)]
    plant: PlantKind | None = None
    samples: Annotated[int, Field(ge=1, le=100000)] = 1
    """random draws (per grid point, when there is a grid)"""
    seed: Annotated[int, Field(ge=0)] = 0
    vary: dict[str, Distribution]

    @model_validator(mode="after")
    def _known_parameters(self) -> SweepSpec:
        for key in self.vary:
            if key not in VARIABLE:
                hint = did_you_mean(key, VARIABLE)
                raise ValueError(f"vary: cannot vary {key!r}" + (hint if hint else
                                                                 f"; it can vary {', '.join(VARIABLE)}"))
        return self


@dataclass(frozen=True)
class Sweep:
    """A loaded sweep: its spec, its base scenario, the source file."""

    spec: SweepSpec
    scenario: Scenario
    source: Path

    @property
    def title(self) -> str:
        return self.spec.name or self.source.stem

    @property
    def fingerprint(self) -> str:
        """A digest of everything that determines the rows, to check that a resumed sweep is the same sweep."""
        data = {"spec": self.spec.model_dump(), "scenario": self.scenario.model_dump()}
        return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:16]


def available_sweeps() -> dict[str, Path]:
    """Shipped sweeps by name (``scenarios/sweeps/*.toml``)."""
    return {p.stem: p for p in sorted((scenarios_dir() / "sweeps").glob("*.toml"))}


def load_sweep(name_or_path: str | Path) -> Sweep:
    """Read and validate a sweep (a file, or a shipped sweep's name) and its scenario; problems are ``UserError``s
    naming the file and key."""
    path = resolve_named_file(str(name_or_path), "sweep", available_sweeps(), "quadsim scenarios")
    return sweep_of(read_toml(path), path)


def sweep_of(data: dict[str, Any], path: Path) -> Sweep:
    """A sweep from the contents of its file at ``path`` (validated, its scenario loaded and its distributions'
    reach checked; problems are ``UserError``s naming the file and key)."""
    try:
        spec = SweepSpec.model_validate(data)
    except ValidationError as exc:
        raise UserError(describe_error(exc, SweepSpec, str(path))) from None
    scenario = load_scenario(_sweep_scenario(path, spec.scenario))
    _check_reach(spec, scenario, path)
    from quadsim.controllers import registry

    for name in spec.controllers:
        try:
            registry.lookup(name)
        except UserError as exc:
            raise UserError(f"{path}: controllers: {exc}") from None
    return Sweep(spec=spec, scenario=scenario, source=path)


def _check_reach(spec: SweepSpec, scenario: Scenario, path: Path) -> None:
    """Refuse a distribution whose bounds (or mean, or grid ends) the base scenario does not accept for its key:
    before anything is flown or written, naming the sweep file and the key."""
    for key, dist in sorted(spec.vary.items()):
        section, name = key.split(".")
        for which, value in dist.extremes(VARIABLE[key]):
            number = float(value[0]) if VARIABLE[key] == 1 else [float(v) for v in value]
            try:
                scenario.with_overrides(**{section: {name: number}})
            except UserError as exc:
                reason = str(exc).splitlines()[0].split(": ", 1)[-1]
                raise UserError(f"{path}: vary.\"{key}\".{which}: the scenario does not accept {key} = {number} "
                                f"({reason})") from None


def _sweep_scenario(path: Path, name: str) -> Path:
    """A sweep's ``scenario``: a path relative to the sweep file, else a shipped scenario's name; refused naming the
    sweep file and its key."""
    try:
        return resolve_scenario(str(path.parent / name) if name.endswith(".toml") or "/" in name else name)
    except UserError as exc:
        raise UserError(f"{path}: scenario: {exc}") from None


def parameter_columns(spec: SweepSpec) -> list[str]:
    """Column names of the varied parameters (vectors get one column per component)."""
    cols = []
    for key in sorted(spec.vary):
        cols += [key] if VARIABLE[key] == 1 else [f"{key}.{c}" for c in COMPONENTS]
    return cols


@dataclass(frozen=True)
class SweptParameter:
    """A varied parameter as the rows hold it: its key, its columns (one, or x, y, z of a vector) and its unit."""

    key: str
    columns: tuple[str, ...]
    unit: str


def swept_parameters(spec: SweepSpec) -> list[SweptParameter]:
    """The varied parameters, each with its row columns and unit (for plots)."""
    return [SweptParameter(key, tuple(c for c in parameter_columns(spec) if c == key or c.startswith(f"{key}.")),
                           UNITS[key]) for key in sorted(spec.vary)]


def _vector(value: Bound, size: int) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    return np.full(size, float(v)) if v.ndim == 0 else v


def _grid_values(dist: Distribution, size: int) -> list[np.ndarray]:
    if dist.values is not None:
        return [_vector(v, size) for v in dist.values]
    lo, hi = _vector(dist.low, size), _vector(dist.high, size)
    return [lo + (hi - lo) * f for f in np.linspace(0.0, 1.0, dist.count)]


def sample_points(spec: SweepSpec) -> list[dict[str, np.ndarray]]:
    """Every sample's parameters: the grid's Cartesian product times ``samples`` random draws.

    Sample i draws its random parameters, in sorted key order, from ``default_rng([seed, i])``.
    """
    keys = sorted(spec.vary)
    grid_keys = [k for k in keys if spec.vary[k].distribution == "grid"]
    random_keys = [k for k in keys if spec.vary[k].distribution != "grid"]
    grid = list(itertools.product(*[_grid_values(spec.vary[k], VARIABLE[k]) for k in grid_keys])) or [()]
    draws = spec.samples if random_keys else 1
    points = []
    for g, _ in itertools.product(range(len(grid)), range(draws)):
        index = len(points)
        rng = np.random.default_rng([spec.seed, index])
        point = dict(zip(grid_keys, grid[g]))
        for key in random_keys:
            dist, size = spec.vary[key], VARIABLE[key]
            if dist.distribution == "uniform":
                point[key] = rng.uniform(_vector(dist.low, size), _vector(dist.high, size))
            else:
                point[key] = rng.normal(_vector(dist.mean, size), _vector(dist.std, size))
        points.append(point)
    return points


ESTIMATE_FLIGHT_S = 1.0
"""s of simulated flight per controller timed by ``estimate_seconds``."""


def estimate_seconds(sweep: Sweep, workers: int) -> float:
    """Wall time the sweep should take on ``workers`` processes, from one short flight of each controller on the
    base scenario (``ESTIMATE_FLIGHT_S`` of it), scaled to the scenario's duration and the number of samples."""
    import time

    from quadsim.sim.flight import prepare_flight
    from quadsim.sim.loop import fly

    scenario = sweep.scenario
    short = scenario.with_overrides(duration=min(ESTIMATE_FLIGHT_S, scenario.duration))
    per_sample = 0.0
    for controller in sweep.spec.controllers:
        start = time.perf_counter()
        fly(prepare_flight(short, controller, sweep.spec.plant))
        per_sample += (time.perf_counter() - start) * scenario.duration / short.duration
    return per_sample * sample_count(sweep.spec) / max(1, workers)


MAX_FLIGHTS = 100_000
"""The most flights a sweep runs unless told it may run more (``run_sweep(max_flights=...)``, ``--max-flights``)."""


def sample_count(spec: SweepSpec) -> int:
    """How many samples a sweep has (the grid's points times the random draws), counted without listing them."""
    keys = spec.vary.values()
    draws = spec.samples if any(d.distribution != "grid" for d in keys) else 1
    return math.prod(d.sizes() for d in keys) * draws


def flight_count(spec: SweepSpec) -> int:
    """How many flights a sweep is: its samples times its controllers."""
    return sample_count(spec) * len(spec.controllers)


def describe_size(spec: SweepSpec) -> str:
    """``24 samples x 6 controllers = 144 flights``."""
    samples, controllers = sample_count(spec), len(spec.controllers)
    flights = samples * controllers
    return (f"{samples:,} sample{'s' if samples != 1 else ''} x {controllers} controller"
            f"{'s' if controllers != 1 else ''} = {flights:,} flight{'s' if flights != 1 else ''}")


def check_size(sweep: Sweep, max_flights: int = MAX_FLIGHTS) -> int:
    """The sweep's flight count, or a UserError when it exceeds ``max_flights`` (before anything is listed)."""
    flights = flight_count(sweep.spec)
    if flights > max_flights:
        raise UserError(f"{sweep.source}: {describe_size(sweep.spec)}, more than the {max_flights:,} a sweep runs "
                        f"unless told (--max-flights {flights})")
    return flights


def flight_seed(spec: SweepSpec, index: int) -> int:
    """The noise seed of sample ``index``'s flights (the same for every controller)."""
    return int(np.random.SeedSequence([spec.seed, index, 1]).generate_state(1)[0])


def sample_scenario(sweep: Sweep, point: dict[str, np.ndarray], index: int) -> Scenario:
    """The base scenario with a sample's parameters in place (validated: a hopeless draw raises UserError)."""
    sections: dict[str, dict[str, Any]] = {}
    for key, value in point.items():
        section, name = key.split(".")
        sections.setdefault(section, {})[name] = float(value[0]) if VARIABLE[key] == 1 else [float(v) for v in value]
    if sweep.spec.plant is not None:
        sections.setdefault("plant", {})["kind"] = sweep.spec.plant
    scenario = sweep.scenario.with_overrides(**sections)
    return scenario.with_overrides(seed=flight_seed(sweep.spec, index))  # type: ignore[arg-type]


def parameter_values(spec: SweepSpec, point: dict[str, np.ndarray]) -> dict[str, float]:
    """A sample's parameters as flat columns."""
    out = {}
    for key in sorted(spec.vary):
        value = point[key]
        if VARIABLE[key] == 1:
            out[key] = float(value[0])
        else:
            out.update({f"{key}.{c}": float(v) for c, v in zip(COMPONENTS, value)})
    return out


METRIC_COLUMNS = ["status", "reason", "rmse_position", "max_position_error", "final_position_error", "max_tilt_deg",
                  "saturation_fraction", "energy_J", "mpc_fallbacks", "flight_wall_s", "row_end"]
"""``row_end`` is always 1: a line torn by a killed process lacks it, and is dropped on resume."""


def row_columns(spec: SweepSpec) -> list[str]:
    return ["sample", "controller"] + parameter_columns(spec) + METRIC_COLUMNS


@dataclass(frozen=True)
class SampleTask:
    """One flight of a sweep, for a worker: the sample's scenario, the controller, and the row's leading columns."""

    index: int
    controller: str
    scenario: Scenario | None
    parameters: dict[str, float]
    error: str = ""
    """Set when the sample's scenario itself is invalid: the row is an error without a flight."""


def run_task(task: SampleTask) -> dict[str, Any]:
    """Fly one task and make its row; any exception becomes an ``error`` row (it never stops the sweep)."""
    from quadsim.batch.parallel import one_blas_thread, stop_if_requested
    from quadsim.outputs.metrics import metrics
    from quadsim.sim.flight import prepare_flight
    from quadsim.sim.loop import fly

    one_blas_thread()  # on a Dask worker too, which has no initializer of ours
    row: dict[str, Any] = {"sample": task.index, "controller": task.controller, **task.parameters, "row_end": 1}
    if task.error:
        return {**row, "status": "error", "reason": task.error}
    try:
        run = fly(prepare_flight(task.scenario, controller=task.controller), progress=stop_if_requested)
        m = metrics(run)
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # a failing run is a result of the sweep
        return {**row, "status": "error", "reason": f"{type(exc).__name__}: {exc}".replace("\n", " ")}
    return {
        **row, "status": m["status"], "reason": m["reason"], "rmse_position": m["rmse"].get("position"),
        "max_position_error": m["max_abs_error"].get("position"), "final_position_error": m["final_position_error_m"],
        "max_tilt_deg": m["max_tilt_deg"], "saturation_fraction": m["saturation_fraction"],
        "energy_J": m["energy_J"], "mpc_fallbacks": m.get("mpc_fallbacks"), "flight_wall_s": m["wall_time_s"],
    }


def tasks(sweep: Sweep, done: set[tuple[int, str]] = frozenset()) -> list[SampleTask]:
    """Every (sample, controller) flight not in ``done``, samples first."""
    out = []
    for index, point in enumerate(sample_points(sweep.spec)):
        params = parameter_values(sweep.spec, point)
        try:
            scenario, error = sample_scenario(sweep, point, index), ""
        except UserError as exc:
            scenario, error = None, str(exc)
        for controller in sweep.spec.controllers:
            if (index, controller) not in done:
                out.append(SampleTask(index, controller, scenario, params, error))
    return out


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
        """Begin the file with its header and the rows kept (rewritten, so a torn line is gone)."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.path.open("w", newline="", encoding="utf-8") as f:
            writer = csv.DictWriter(f, fieldnames=self.columns)
            writer.writeheader()
            writer.writerows(keep)

    def append(self, row: dict[str, Any]) -> None:
        with self.path.open("a", newline="", encoding="utf-8") as f:
            csv.DictWriter(f, fieldnames=self.columns).writerow({k: _cell(row.get(k)) for k in self.columns})
            f.flush()


def _cell(value: Any) -> Any:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    return value


def summarize(rows: list[dict[str, Any]], controllers: list[str]) -> list[dict[str, Any]]:
    """Per controller: runs, success rate (completed), RMSE median and 95th percentile, worst case."""
    out = []
    for name in controllers:
        mine = [r for r in rows if r["controller"] == name]
        completed = [r for r in mine if r["status"] == "completed"]
        rmse = np.array([float(r["rmse_position"]) for r in completed if r.get("rmse_position") not in (None, "")])
        failures = {s: sum(r["status"] == s for r in mine) for s in ("crashed", "diverged", "error")}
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

    head = ["controller", "runs", "success", "RMSE median [m]", "RMSE p95 [m]", "worst [m]", "crashed", "diverged",
            "error"]

    def fmt(v: float) -> str:
        return "-" if v != v else f"{v:.3g}"

    body = [[s["controller"], str(s["runs"]), f"{100 * s['success_rate']:.0f}%", fmt(s["rmse_median_m"]),
             fmt(s["rmse_p95_m"]), fmt(s["rmse_worst_m"]), str(s["crashed"]), str(s["diverged"]), str(s["error"])]
            for s in summary]
    return text_table(head, body)


@dataclass(frozen=True)
class SweepResult:
    """What a sweep leaves: every row (earlier ones included on resume), the summary, and whether it finished."""

    rows: list[dict[str, Any]]
    summary: list[dict[str, Any]]
    complete: bool
    files: list[Path]


def run_sweep(sweep: Sweep, out_dir: Path, workers: int = 1, cluster: str | None = None, resume: bool = False,
              on_row=None, max_flights: int = MAX_FLIGHTS) -> SweepResult:
    """Fly every missing (sample, controller) of a sweep, appending rows as they land, then write the summary.

    ``on_row(row, done, total)`` is called for each new row. Refuses (UserError) a sweep of more than
    ``max_flights`` flights (before listing them), and to write into a folder that holds another sweep's rows, or
    this sweep's rows without ``resume``.
    """
    from quadsim.batch.parallel import run_all
    from quadsim.outputs.artifacts import write_json

    check_size(sweep, max_flights)
    out_dir = Path(out_dir)
    log = RowLog(out_dir / "rows.csv", row_columns(sweep.spec))
    meta_path = out_dir / "sweep.json"
    kept: list[dict[str, Any]] = []
    if log.path.exists() or meta_path.exists():
        if not resume:
            raise UserError(f"{out_dir} already holds a sweep's rows; add --resume to continue it, or choose another "
                            "--out")
        meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
        if meta.get("fingerprint") != sweep.fingerprint:
            raise UserError(f"{out_dir}: --resume: its rows belong to a different sweep (the file or its scenario "
                            "changed)")
        kept = log.read()
    write_json(meta_path, {"sweep": str(sweep.source), "title": sweep.title, "fingerprint": sweep.fingerprint,
                           "controllers": sweep.spec.controllers, "samples": sample_count(sweep.spec)})
    log.start(kept)
    done = {(int(r["sample"]), r["controller"]) for r in kept}
    todo = tasks(sweep, done)
    total = len(todo) + len(done)
    rows: list[dict[str, Any]] = [dict(r) for r in kept]
    interrupted = False

    def landed(i: int, row: dict[str, Any]) -> None:
        nonlocal interrupted
        if row["status"] == "interrupted":
            interrupted = True  # not a result: it is flown again on resume
            return
        log.append(row)
        rows.append(row)
        if on_row is not None:
            on_row(row, len(rows), total)

    results = run_all(todo, run_task, workers, landed, cluster)
    complete = not interrupted and all(r is not None for r in results)
    rows.sort(key=lambda r: (int(r["sample"]), sweep.spec.controllers.index(r["controller"])))
    typed = [_typed(r, sweep.spec) for r in rows]
    summary = summarize(typed, sweep.spec.controllers)
    files = [log.path, write_json(out_dir / "summary.json", {"sweep": sweep.title, "complete": complete,
                                                             "summary": summary})]
    files += _write_tables(out_dir, typed, summary, row_columns(sweep.spec))
    from quadsim.outputs.plots import save_png
    from quadsim.outputs.sweep_plots import sweep_figures

    for name, fig in sweep_figures(typed, sweep.spec.controllers, swept_parameters(sweep.spec)).items():
        files.append(save_png(fig, out_dir / f"{name}.png"))
    return SweepResult(rows=typed, summary=summary, complete=complete, files=files)


def _typed(row: dict[str, Any], spec: SweepSpec) -> dict[str, Any]:
    """A row with numbers as numbers (rows read back from the CSV are strings)."""
    out = dict(row)
    out["sample"] = int(row["sample"])
    for key in parameter_columns(spec) + METRIC_COLUMNS:
        if key in ("status", "reason"):
            continue
        value = row.get(key)
        out[key] = float(value) if value not in (None, "") else float("nan")
    return out


def _write_tables(out_dir: Path, rows: list[dict[str, Any]], summary: list[dict[str, Any]],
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

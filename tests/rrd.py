"""Reading rerun recordings back in tests (rerun.chunk.RrdReader), independent of quadsim.outputs.record."""

from __future__ import annotations

import warnings
from collections import defaultdict
from pathlib import Path

import numpy as np


def read_recording(path: Path) -> dict[str, dict[str, list]]:
    """entity path -> column name -> list of per-chunk arrow columns (index and data columns)."""
    import rerun.chunk as rc

    out: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # files of interrupted runs have no footer: read by a scan, as intended
        for chunk in rc.RrdReader(str(path)).stream():
            batch = chunk.to_record_batch()
            for name in batch.schema.names:
                if name != "rerun.controls.RowId":
                    out[chunk.entity_path][name].append(batch.column(name))
    return out


def series(entities, entity: str) -> tuple[np.ndarray, np.ndarray]:
    """(sim_time in s, values) of a scalar series, sorted by time; values are (K,) or (K, n) for batches."""
    cols = entities[entity]
    t = np.concatenate([np.asarray(c.cast("int64")) for c in cols["sim_time"]]) * 1e-9
    rows = [np.asarray(v) for c in cols["Scalars:scalars"] for v in c.to_pylist()]
    values = np.array(rows)
    order = np.argsort(t, kind="stable")
    values = values[order]
    return t[order], values[:, 0] if values.shape[1] == 1 else values


def blueprints(path: Path) -> list:
    import rerun.chunk as rc

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return list(rc.RrdReader(str(path)).blueprints())

"""pytest with physics, for your own test suite: fly a controller on quadsim's scenarios and assert on its metrics.

Installed with quadsim as a pytest plugin (the ``pytest11`` entry point), so any test may ask for the fixture::

    def test_my_controller_tracks_the_figure_eight(quadsim_fly):
        flight = quadsim_fly("figure8", "mypkg.ctrl:make_pd", plant="mujoco")
        flight.expect("rmse.position", below=0.05)

``quadsim_fly(scenario, controller, plant=None, **fly_arguments)`` flies as ``quadsim.fly`` does and writes the
run's metrics.json, tracking.png and recording.rrd into the test's temporary folder. ``expect(metric, below=,
above=, equals=)`` fails with the metric, its value, the limit, the flight and where its plot and recording are.
A metric is a key of metrics.json, dotted for nested ones (``rmse.position``, ``max_abs_error.z``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest


@dataclass(frozen=True)
class FlownRun:
    """A flight flown by the ``quadsim_fly`` fixture: its Run and the folder its files were written to."""

    run: Any
    folder: Path

    @property
    def metrics(self) -> dict[str, Any]:
        return self.run.metrics

    def metric(self, key: str) -> Any:
        """A metric by its dotted key (``rmse.position``); KeyError naming the keys there are."""
        value: Any = self.metrics
        for i, part in enumerate(key.split(".")):
            if not isinstance(value, dict) or part not in value:
                where = ".".join(key.split(".")[:i]) or "metrics.json"
                known = ", ".join(sorted(value)) if isinstance(value, dict) else "none"
                raise KeyError(f"no metric {key!r} ({where} has: {known})")
            value = value[part]
        return value

    def expect(self, key: str, below: float | None = None, above: float | None = None, equals: Any = None) -> None:
        """Assert a metric: strictly below ``below``, strictly above ``above``, or equal to ``equals``."""
        value = self.metric(key)
        failed = None
        if below is not None and not value < below:
            failed = f"{key} = {_show(value)}, not below its limit {_show(below)}"
        elif above is not None and not value > above:
            failed = f"{key} = {_show(value)}, not above its limit {_show(above)}"
        elif equals is not None and value != equals:
            failed = f"{key} = {_show(value)}, expected {_show(equals)}"
        if failed:
            run = self.run
            status = f"{run.status}" + (f": {run.reason}" if run.reason else "")
            raise AssertionError(f"{failed} ({run.scenario}: {run.label}, {status}); "
                                 f"plot: {self.folder / 'tracking.png'}, recording: {self.folder / 'recording.rrd'}")


def _show(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, float) else repr(value)


@pytest.fixture
def quadsim_fly(tmp_path: Path):
    """``quadsim_fly(scenario, controller=None, plant=None, **fly_arguments) -> FlownRun`` (module docstring)."""
    import quadsim

    count = [0]

    def fly(scenario, controller=None, plant=None, record: bool = True, **kwargs) -> FlownRun:
        count[0] += 1
        name = controller if isinstance(controller, str) else getattr(controller, "__name__", "controller")
        folder = tmp_path / f"{count[0]:02d}-{Path(str(scenario)).stem}-{name}-{plant or 'default'}".replace(":", "_")
        run = quadsim.fly(scenario, controller, plant, out=folder, record=record, **kwargs)
        return FlownRun(run, folder)

    return fly

"""The closed loop: one fixed-step loop for every controller and plant.

Time is an integer sample counter (``t = k * sample_dt``, never accumulated). At every sample the true state is
read and checked; at every ``updates_every``-th sample the controller sees the state plus its precomputed noise and
the reference window, its wrench goes through the mixer, and the rotor thrusts are held (zero-order hold) while
the plant advances ``physics_steps`` physics steps with the sample's wind. Everything is written into arrays
allocated before take-off; the reference, the noise and the wind were computed before take-off too.

A flight that fails is a result: a crash, a divergence or a Ctrl-C ends the loop early and the Run holds every
complete sample up to then.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from controllers.base import RefWindow
from quadsim import state as S
from quadsim.flight import Flight
from quadsim.run import Run
from quadsim.status import PlantFault, Status

RUNAWAY = 1.0e4
"""Any state entry beyond this magnitude (m, m/s, rad, rad/s) means the flight diverged."""

Progress = Callable[[int, int], None]


def fly(flight: Flight, progress: Progress | None = None, progress_every: int = 0) -> Run:
    """Fly a prepared flight to its end (or until it fails) and return the Run.

    Args:
        flight: from ``quadsim.flight.prepare_flight``.
        progress: called as ``progress(samples_done, samples_total)`` every ``progress_every`` samples.
        progress_every: samples between progress calls (default: about 1% of the flight).
    """
    n, every, steps = flight.n_samples, flight.updates_every, flight.physics_steps
    plant, controller, mixer = flight.plant, flight.controller, flight.mixer
    horizon = controller.preview + 1
    ref_x = np.ascontiguousarray(flight.trajectory.x[::every])
    ref_u = np.ascontiguousarray(flight.trajectory.u[::every])
    n_updates = flight.noise.shape[0]
    has_noise = bool(np.any(flight.noise))
    progress_every = progress_every or max(1, n // 100)

    X = np.empty((n, S.NX))
    Y = np.empty((n, S.NX))
    U = np.empty((n, S.NU))
    TH = np.empty((n, 4))
    E = np.empty((n, S.NX)) if hasattr(controller, "estimate") and _estimates(controller) else None
    saturated = np.zeros(n_updates, dtype=bool)
    solve = np.zeros(n_updates)

    hover = np.full(4, flight.params.hover_rotor_thrust)
    plant.reset(flight.x0, hover)
    controller.reset(flight.x0.copy())
    x = np.empty(S.NX)
    y = flight.x0.copy()
    thrusts = hover.copy()
    u = np.array([flight.params.hover_thrust, 0.0, 0.0, 0.0])
    wind, noise, dt = flight.wind, flight.noise, flight.sample_dt
    status, reason = Status.COMPLETED, ""
    rows = 0
    clock = time.perf_counter_ns
    start = time.perf_counter()
    try:
        for k in range(n):
            plant.read_state(x)
            if not (-RUNAWAY < x.min() and x.max() < RUNAWAY):
                status, reason = Status.DIVERGED, f"state left the finite range at t = {k * dt:.3f} s"
                break
            X[k] = x
            if math.cos(x[S.PHI]) * math.cos(x[S.THETA]) < 0.0:
                # keep this last sample: a valid state, with the command that was being held
                Y[k], U[k], TH[k] = y, u, thrusts
                if E is not None:
                    E[k] = controller.estimate
                rows = k + 1
                status, reason = Status.CRASHED, f"tilted past 90 degrees at t = {k * dt:.3f} s"
                break
            if k % every == 0:
                j = k // every
                if has_noise:
                    np.add(x, noise[j], out=y)
                else:
                    y[:] = x
                t0 = clock()
                u = controller.update(k * dt, y, RefWindow(ref_x[j:j + horizon], ref_u[j:j + horizon]))
                solve[j] = (clock() - t0) * 1e-9
                if not (np.isfinite(u).all()):
                    status, reason = Status.DIVERGED, f"controller returned a non-finite command at t = {k * dt:.3f} s"
                    break
                _, saturated[j] = mixer.allocate(u, out=thrusts)
            Y[k] = y
            U[k] = u
            TH[k] = thrusts
            if E is not None:
                E[k] = controller.estimate
            rows = k + 1
            plant.advance(thrusts, wind[k], steps)
            if progress is not None and rows % progress_every == 0:
                progress(rows, n)
    except PlantFault as fault:
        status, reason = fault.status, f"{fault.reason} at t = {rows * dt:.3f} s"
    except KeyboardInterrupt:
        status, reason = Status.INTERRUPTED, f"interrupted at t = {rows * dt:.3f} s"
    wall = time.perf_counter() - start
    if progress is not None:
        progress(rows, n)

    updates = (rows + every - 1) // every
    traj = flight.trajectory
    return Run(
        scenario=flight.scenario.title, controller=flight.controller_name, plant=plant.kind,
        seed=flight.scenario.seed, duration_s=flight.scenario.duration, physics_dt=plant.physics_dt,
        control_rate_hz=flight.rate_hz, sample_dt=dt,
        t=traj.t[:rows].copy(), x=X[:rows], x_ref=traj.x[:rows].copy(), referenced=traj.referenced, free=traj.free,
        y=Y[:rows], estimate=None if E is None else E[:rows], u=U[:rows], thrust=TH[:rows], wind=wind[:rows].copy(),
        update_rows=np.arange(updates) * every, saturated=saturated[:updates], solve_time_s=solve[:updates],
        thrust_limits=(mixer.thrust_min, mixer.thrust_max), rotor_disc_area=flight.params.rotor_disc_area,
        air_density=flight.params.air_density, status=status, reason=reason, wall_time_s=wall,
        controller_stats=dict(controller.stats()),
    )


def _estimates(controller) -> bool:
    """Whether a controller keeps a state estimate (its ``estimate`` attribute is an array)."""
    return isinstance(getattr(controller, "estimate", None), np.ndarray)

"""Flying many flights at once: in this process, on a local process pool, or on a Dask cluster.

A ``quadsim.sim.plan.FlightRequest`` is everything a worker needs to plan, build and fly one flight (a validated
scenario, the controller, the plant and overrides); it is small and picklable, and the worker builds the plant and
the controller itself (``fly_request``). ``run_all`` hands tasks to workers and calls back with each result as it
arrives; results are returned in the order of the tasks, so nothing depends on the number of workers or the order
in which they finish.

A stop signal (Ctrl-C, SIGTERM, SIGHUP: ``quadsim.interrupts``), to this process or to its whole process group, is
handled by this process alone: pool workers and the fork server they come from ignore them. While the pool runs,
the signals are held (``interrupts.held``) so that none lands inside ``concurrent.futures``' bookkeeping (one
did, and hung the pool's shutdown for good); a signal noted cancels what has not started and sets a shared stop
flag that every flight in the air checks at each progress tick (about 1% of its samples), so those flights end as
"interrupted" and come back as results; ``run_all`` then returns what it has, the pool shut down.

On a Dask cluster the same holds through a distributed ``Event`` of the run's own: a stop sets it, and every
flight in the air on the cluster's workers reads it at its progress ticks (at most every ``CLUSTER_POLL_S``, each
read a question to the scheduler) and ends as "interrupted", freeing its worker (the cluster's processes are not
ours to signal, and cancelling a Dask future does not stop a task that has started).

A pool worker never outlives the process that owns the pool, however that one ends (SIGKILL, the OOM killer): it
watches its owner (``os.pidfd_open`` on Linux, else by polling) and exits the moment the owner has gone. The fork
server ends by itself when its owner's pipe closes, and the resource tracker when the last of them has.
"""

from __future__ import annotations

import multiprocessing
import os
import select
import signal
import threading
import time
import uuid
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import TYPE_CHECKING, Any

from quadsim.interrupts import STOP_SIGNALS, held, ignored_by_children
from quadsim.sim.status import Status

if TYPE_CHECKING:
    from quadsim.sim.plan import FlightRequest
    from quadsim.sim.run import Run


_stop = None
"""In a pool worker: the pool's shared stop flag (a multiprocessing Event), set by ``_init_worker``."""

_task_stop = threading.local()
"""On a Dask worker's thread: ``flag``, the stop flag of the task it runs (``_on_cluster``), or None."""

CLUSTER_POLL_S = 0.2
"""How often, at most, a flight on a Dask worker asks the scheduler whether its run has been stopped (s)."""

_cache = None
"""In a worker process (a pool's or a Dask cluster's): the vehicle files and designs its flights share
(``worker_cache``)."""


def worker_cache():
    """The ``quadsim.sim.build_cache.BuildCache`` of this worker process, made at its first flight: every flight
    the worker builds after that reads the same vehicle files and copies the same built-in designs."""
    global _cache
    if _cache is None:
        from quadsim.sim.build_cache import BuildCache

        _cache = BuildCache()
    return _cache


def _init_worker(stop, owner: int) -> None:
    global _stop
    _stop = stop
    for s in STOP_SIGNALS:  # the owner decides when to stop, through the flag (a signal to the group reaches us too)
        signal.signal(s, signal.SIG_IGN)
    end_with(owner)
    one_blas_thread()


ORPHANED_EXIT = 70
"""A pool worker's exit status when its owner has gone (EX_SOFTWARE; nobody is left to read it)."""

OWNER_POLL_S = 0.5
"""Where the owner cannot be watched by a pidfd (not Linux), how often a worker checks that it is still there."""


def end_with(owner: int) -> None:
    """End this process at once (``os._exit``: no result is owed to anyone) as soon as process ``owner`` has ended.

    A daemon thread waits on a pidfd of the owner (Linux 5.3 and later: readable when the process has exited, with
    no polling), or else checks every ``OWNER_POLL_S`` that the owner still exists.
    """
    try:
        fd = os.pidfd_open(owner)
    except ProcessLookupError:  # gone already
        os._exit(ORPHANED_EXIT)
    except (AttributeError, OSError):  # no pidfd here
        fd = None

    def watch() -> None:
        if fd is not None:
            select.select([fd], [], [])
        else:
            while _alive(owner):
                threading.Event().wait(OWNER_POLL_S)
        os._exit(ORPHANED_EXIT)

    threading.Thread(target=watch, name="quadsim-owner-watch", daemon=True).start()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def one_blas_thread() -> None:
    """Limit this process's BLAS libraries to one thread for good. A worker beside other workers gains nothing
    from more, and a BLAS thread left busy-waiting after a design's products takes a core from the next flight
    (measured: two flights at once each ran 40-70 % slower before this)."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")


def stop_if_requested(done: int = 0, total: int = 0) -> None:
    """A ``fly`` progress callback: raises KeyboardInterrupt in a pool worker whose pool is stopping, or in a task
    on a Dask worker whose run has been stopped."""
    flag = _stop if _stop is not None else getattr(_task_stop, "flag", None)
    if flag is not None and flag.is_set():
        raise KeyboardInterrupt


class _ClusterStop:
    """A run's stop flag on a Dask cluster: its distributed ``Event`` (by name), asked at most every
    ``CLUSTER_POLL_S``; once set, set for good."""

    def __init__(self, name: str):
        from distributed import Event

        self._event = Event(name)
        self._set = False
        self._next = 0.0

    def is_set(self) -> bool:
        now = time.monotonic()
        if not self._set and now >= self._next:
            self._next = now + CLUSTER_POLL_S
            self._set = bool(self._event.is_set())
        return self._set


def _on_cluster(work: Callable[[Any], Any], item: Any, stop_name: str) -> Any:
    """``work(item)`` on a Dask worker, with the run's stop flag (``stop_if_requested`` reads it) for its thread."""
    _task_stop.flag = _ClusterStop(stop_name)
    try:
        return work(item)
    finally:
        _task_stop.flag = None


def fly_request(request: FlightRequest) -> Run:
    """Plan, build (with the worker's ``worker_cache``) and fly one request in this worker process; returns the Run
    (interrupted if the pool is stopping)."""
    from quadsim.sim.flight import build_flight
    from quadsim.sim.loop import Hooks, fly
    from quadsim.sim.plan import plan_flight

    one_blas_thread()  # on a Dask worker too, which has no initializer of ours
    return fly(build_flight(plan_flight(request), worker_cache()), Hooks(progress=stop_if_requested))


def default_workers() -> int:
    """All the cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def run_all(
    items: Sequence[Any],
    work: Callable[[Any], Any],
    workers: int = 1,
    on_result: Callable[[int, Any], None] | None = None,
    cluster: str | None = None,
    order: Sequence[int] | None = None,
) -> list[Any]:
    """``[work(item) for item in items]``, on ``workers`` processes (1: in this process) or a Dask cluster.

    ``work`` must be a module-level function (it is pickled by name). ``on_result(index, result)`` is called in
    this process as each result arrives. ``order`` is the order in which items are handed out (indices; default
    their own); results are returned in the items' order whatever it is. An exception raised by ``work``
    propagates; callers that must survive a failing item catch it inside ``work``. After Ctrl-C the list holds
    None for items that never ran.
    """
    order = list(range(len(items))) if order is None else list(order)
    if cluster is not None:
        return _run_dask(items, work, cluster, on_result, order)
    results: list[Any] = [None] * len(items)
    if workers <= 1 or len(items) <= 1:
        try:
            for i, item in enumerate(items):
                results[i] = work(item)
                if on_result is not None:
                    on_result(i, results[i])
                if _interrupted(results[i]):
                    break
        except KeyboardInterrupt:  # between flights (a flight itself ends as "interrupted"): stop, keep the rest
            pass
        return results
    return _run_pool(items, work, workers, on_result, order, results)


POLL_S = 0.1
"""How often the pool's owner looks for a stop signal noted while it waits for results (s)."""


def _run_pool(items, work, workers: int, on_result, order: list[int], results: list[Any]) -> list[Any]:
    """``run_all`` on a local process pool. Stop signals are held for the pool's whole life (see the module's
    docstring); the first one is delivered to its handler once the pool has shut down, and a KeyboardInterrupt
    from that handler (Ctrl-C's, or the command line's for SIGTERM) is the stop this function has already made."""
    context = _context()
    _start_server(context)
    stop = context.Event()
    pending: dict = {}
    stopping = False

    def stop_all() -> None:
        nonlocal stopping
        stopping = True
        stop.set()  # flights in the air end as "interrupted" at their next progress tick
        for future in pending:
            future.cancel()

    try:
        with held() as signals:
            pool = ProcessPoolExecutor(max_workers=min(workers, len(items)), mp_context=context,
                                       initializer=_init_worker, initargs=(stop, os.getpid()))
            try:
                for i in order:
                    pending[pool.submit(work, items[i])] = i
                while pending:
                    if signals.caught and not stopping:
                        stop_all()
                    done, _ = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
                    for future in done:
                        i = pending.pop(future)
                        if future.cancelled():
                            continue
                        results[i] = future.result()
                        if _interrupted(results[i]) and not stopping:
                            stop_all()
                        if on_result is not None:
                            on_result(i, results[i])
            finally:
                if pending:  # an error here: the flights still in the air are not waited for to their end
                    stop.set()
                pool.shutdown(wait=True, cancel_futures=True)
    except KeyboardInterrupt:  # the held signal, delivered: the pool has stopped and shut down already
        pass
    return results


PRELOAD = ["quadsim.sim.flight", "quadsim.sim.loop", "quadsim.outputs.metrics"]
"""Imported once by the fork server, so that every worker starts with them loaded."""


def _context():
    """forkserver where there is one: workers fork from a clean, single-threaded server with quadsim imported
    (this process may already run threads - rerun's, tqdm's - that fork would copy in a broken state)."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(PRELOAD)
        return context
    return multiprocessing.get_context("spawn")


def start_early(workers: int) -> None:
    """Start the fork server now (for ``workers`` > 1), so that it imports quadsim while this process goes on with
    its own start-up; a pool created later forks its workers from it at once."""
    if workers > 1:
        _start_server(_context())


def _start_server(context) -> None:
    """Start the fork server (if this context has one and it is not running yet), ignoring the stop signals, so
    that a signal to the whole process group leaves it to this process to stop the pool (a fork server killed by
    SIGTERM breaks every worker's sentinel: the pool fails with BrokenProcessPool and its workers are orphaned)."""
    if context.get_start_method() == "forkserver":
        from multiprocessing import forkserver

        with ignored_by_children():
            forkserver.ensure_running()


def _interrupted(result: Any) -> bool:
    return getattr(result, "status", None) == Status.INTERRUPTED


def _run_dask(items, work, address: str, on_result, order: list[int]) -> list[Any]:
    """The same on a Dask distributed cluster (``tcp://scheduler:8786``); needs the ``cluster`` extra."""
    try:
        from distributed import Client, Event, as_completed
    except ImportError:
        from quadsim.errors import UserError

        raise UserError("--cluster needs Dask distributed: pip install 'quadsim[cluster]'") from None
    results: list[Any] = [None] * len(items)
    with Client(address) as client:
        stop_name = f"quadsim-stop-{uuid.uuid4().hex}"  # this run's own, whatever else the cluster runs
        stop = Event(stop_name, client=client)
        futures = {client.submit(_on_cluster, work, items[i], stop_name, pure=False): i for i in order}
        try:
            for future in as_completed(futures):
                i = futures[future]
                results[i] = future.result()
                if on_result is not None:
                    on_result(i, results[i])
        except KeyboardInterrupt:  # the cluster's workers are not ours to signal: what is flying stops by the flag
            stop.set()
            client.cancel(list(futures))  # and what has not started never does
    return results

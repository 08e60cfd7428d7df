"""The signals that stop quadsim (Ctrl-C, SIGTERM, SIGHUP), and holding them off over work that must not be cut.

A stop signal ends a command the way Ctrl-C does: flights end as interrupted, what was flown is written, a sweep
keeps its rows, and the exit code says which signal it was (128 + its number: 130 SIGINT, 143 SIGTERM, 129
SIGHUP, the shells' convention). The command line installs ``StopSignals`` for its lifetime; its handler raises
``Interrupted``, a ``KeyboardInterrupt``, so every path that already handles Ctrl-C handles the others too.

Python runs signal handlers in the main thread between two bytecodes, wherever it is, so an exception raised by
one can land inside code that must not be cut short: a block of the recording half sent, or
``concurrent.futures``' own bookkeeping (a future's lock taken and never released, a work item queued but not
numbered), which is how a SIGTERM used to hang ``ProcessPoolExecutor.shutdown`` for good. ``held`` replaces the
handlers by one that only notes the signal, for the duration of such a section, and delivers the first signal
noted to the handler that was there when the section ends. That works whichever thread the kernel chose for the
signal (masking it in the main thread does not: rerun's and the pool's threads would take it instead).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
"""Ctrl-C, what schedulers, ``timeout`` and systemd send, and what a closing terminal sends."""


def exit_code(signum: int) -> int:
    """The exit code of a command stopped by signal ``signum`` (128 + its number, as a shell reports it)."""
    return 128 + int(signum)


class Interrupted(KeyboardInterrupt):
    """A stop signal, raised where Ctrl-C's KeyboardInterrupt would be. ``signum`` is the signal's number."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)


class StopSignals:
    """Every stop signal raises ``Interrupted`` while this is entered (in the main thread; elsewhere it does
    nothing, since only the main thread may handle signals). ``received`` lists the signals that arrived, first
    first, also those that ``held`` delivered late."""

    def __init__(self) -> None:
        self.received: list[int] = []
        self._previous: dict[int, object] = {}

    def _handle(self, signum: int, frame) -> None:
        self.received.append(signum)
        raise Interrupted(signum)

    def __enter__(self) -> StopSignals:
        if threading.current_thread() is threading.main_thread():
            self._previous = {s: signal.signal(s, self._handle) for s in STOP_SIGNALS}
        return self

    def __exit__(self, *exc) -> None:
        for s, handler in self._previous.items():
            signal.signal(s, handler)  # type: ignore[arg-type]
        self._previous = {}


class Held:
    """What ``held`` yields: ``caught`` lists the stop signals that arrived during the section, first first."""

    def __init__(self) -> None:
        self.caught: list[int] = []


@contextlib.contextmanager
def held(on_signal: Callable[[int], None] | None = None) -> Iterator[Held]:
    """Hold off the stop signals for the duration: each is noted (and passed to ``on_signal``, which must only do
    what is safe between any two bytecodes of this thread), and the first is delivered to the handler that was
    there once the section has ended, as if it had arrived then. Signals that are ignored stay ignored; a signal
    whose handler was the default one (a library caller that installed none) is raised again with the default
    action restored, so it still ends the process, after the section. Outside the main thread, does nothing."""
    state = Held()
    if threading.current_thread() is not threading.main_thread():
        yield state
        return

    def note(signum: int, frame) -> None:
        state.caught.append(signum)
        if on_signal is not None:
            on_signal(signum)

    previous = {}
    for s in STOP_SIGNALS:
        handler = signal.getsignal(s)
        if handler is not signal.SIG_IGN and handler is not None:
            previous[s] = signal.signal(s, note)
    try:
        yield state
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        if state.caught:
            signal.raise_signal(state.caught[0])  # to the handler restored above, at once


@contextlib.contextmanager
def ignored_by_children() -> Iterator[None]:
    """The stop signals ignored, and held back from this process, while it starts a helper process that must
    outlive a signal sent to the whole process group (``multiprocessing``'s fork server: a SIGTERM to the group
    would kill it, and with it every pool worker's sentinel). An ignored disposition survives ``exec``, so the
    helper starts ignoring them; this process gets any that arrived meanwhile once its handlers are back (Linux
    queues a blocked signal even while it is ignored). Outside the main thread, does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    terminating = {signal.SIGTERM, signal.SIGHUP}  # SIGINT: the fork server ignores it itself
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, terminating)
    previous = {s: signal.signal(s, signal.SIG_IGN) for s in terminating}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)

"""Stop signals (quadsim/interrupts.py), raised in this process with signal.raise_signal: the kernel's delivery and
Python's handler machinery are the independent part; what is checked is when, and as what, each one lands."""

from __future__ import annotations

import signal

import pytest

from quadsim.interrupts import STOP_SIGNALS, Interrupted, StopSignals, exit_code, held


def test_exit_codes_are_128_plus_the_signal_number():
    assert [exit_code(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)] == [130, 143, 129]


@pytest.mark.parametrize("signum", STOP_SIGNALS, ids=lambda s: signal.Signals(s).name)
def test_stop_signals_raise_interrupted_naming_the_signal_and_are_restored(signum):
    before = {s: signal.getsignal(s) for s in STOP_SIGNALS}
    with StopSignals() as stops:
        with pytest.raises(Interrupted) as caught:
            signal.raise_signal(signum)
    assert caught.value.signum == signum and isinstance(caught.value, KeyboardInterrupt)
    assert stops.received == [signum]
    assert {s: signal.getsignal(s) for s in STOP_SIGNALS} == before


def test_a_held_signal_lands_when_the_section_ends_not_inside_it():
    reached = []
    with StopSignals() as stops:
        with pytest.raises(Interrupted) as caught:
            with held() as section:
                signal.raise_signal(signal.SIGTERM)
                reached.append("after the signal")  # the section runs to its end
                signal.raise_signal(signal.SIGHUP)
                reached.append("after the second")
    assert reached == ["after the signal", "after the second"]
    assert section.caught == [signal.SIGTERM, signal.SIGHUP]
    assert caught.value.signum == signal.SIGTERM  # the first one is delivered, once
    assert stops.received == [signal.SIGTERM]


def test_held_defers_ctrl_c_for_a_library_caller_too():
    """Without the command line's handlers: Python's own SIGINT handler gets it after the section. (Python's own
    is installed here: a process started in the background by a shell inherits SIGINT ignored, and keeps it.)"""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        noted = []
        with pytest.raises(KeyboardInterrupt):
            with held(on_signal=noted.append):
                signal.raise_signal(signal.SIGINT)
                assert noted == [signal.SIGINT]  # at once, inside the section
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, previous)


def test_held_sections_nest_and_an_ignored_signal_stays_ignored():
    previous = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        with StopSignals():
            signal.signal(signal.SIGHUP, signal.SIG_IGN)
            with pytest.raises(Interrupted):
                with held() as outer:
                    with held() as inner:
                        signal.raise_signal(signal.SIGHUP)  # ignored: noted by no one
                        signal.raise_signal(signal.SIGINT)
                    assert inner.caught == [signal.SIGINT] and outer.caught == [signal.SIGINT]
            assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGHUP, previous)


def test_nothing_is_held_without_a_signal():
    with StopSignals() as stops:
        with held() as section:
            pass
    assert section.caught == [] and stops.received == []


def test_the_interruption_says_its_signal():
    with StopSignals(), pytest.raises(Interrupted, match="^SIGTERM$"):
        signal.raise_signal(signal.SIGTERM)


def test_outside_the_main_thread_nothing_is_installed_and_nothing_fails():
    """Only the main thread may handle signals: there, StopSignals and held do nothing (the same object, used in the
    main thread first, included)."""
    import threading

    stops = StopSignals()
    with stops:
        pass
    errors, seen = [], []

    def elsewhere():
        try:
            with StopSignals():  # a fresh one, never entered in the main thread
                pass
            with stops, held() as section:
                seen.append((signal.getsignal(signal.SIGTERM), section.caught))
        except Exception as exc:  # reported to the main thread below
            errors.append(exc)

    thread = threading.Thread(target=elsewhere)
    thread.start()
    thread.join()
    assert errors == [] and seen == [(signal.SIG_DFL, [])]

"""Stop requests (Ctrl-C, SIGTERM) are held off FMU code and raised between ticks."""

from __future__ import annotations

import signal

import pytest

from rpo.systems.master import interrupts
from rpo.systems.master.interrupts import Terminated, check, deferred, orderly_stop


@pytest.fixture(autouse=True)
def default_sigint():
    # pytest may run with SIGINT ignored (started in the background): these tests need Python's default
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


@pytest.mark.parametrize("signum, raised", [(signal.SIGINT, KeyboardInterrupt), (signal.SIGTERM, Terminated)])
def test_a_request_inside_fmu_code_is_raised_at_the_next_check(signum, raised):
    with orderly_stop():
        with deferred():
            signal.raise_signal(signum)  # as if it arrived inside an FMU's doStep: only recorded
            inside = "not raised"
        assert inside == "not raised"
        with pytest.raises(raised) as info:
            check()
        assert type(info.value) is raised  # a Ctrl-C is not reported as SIGTERM
        check()  # once per request


def test_outside_fmu_code_a_request_raises_at_once():
    with orderly_stop(), pytest.raises(Terminated):
        signal.raise_signal(signal.SIGTERM)


def test_a_second_request_while_the_first_waits_raises_at_once():
    # an FMU that never returns must not make the process unstoppable
    with orderly_stop(), deferred():
        signal.raise_signal(signal.SIGINT)
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)


def test_an_ignored_ctrl_c_stays_ignored_and_handlers_are_restored():
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    term_before = signal.getsignal(signal.SIGTERM)
    with orderly_stop():
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) is interrupts._on_stop
        with deferred():
            signal.raise_signal(signal.SIGINT)
        check()  # nothing was recorded
    assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    assert signal.getsignal(signal.SIGTERM) is term_before


def test_ctrl_c_handler_is_installed_and_given_back():
    with orderly_stop():
        assert signal.getsignal(signal.SIGINT) is interrupts._on_stop
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler

"""No exception leaves an FMI entry point (rpo.fmus._guard), checked in-process.

pythonfmu's C wrapper frees the instance when a Python entry point raises and
frees it again at fmi2FreeInstance (tests/systems/test_no_crash.py shows the
crash); these tests check the Python side: what a failing call returns and
logs, and that the instance refuses to step afterwards.
"""

import math

import pytest

from rpo.fmus._guard import ENTRY_POINTS


def _controller():
    from rpo.fmus.rpo_controller_fmu import RpoController

    fmu = RpoController(instance_name="ctl", resources=".")
    fmu.setup_experiment(0.0, None, None)
    fmu.exit_initialization_mode()
    return fmu


def _errors(fmu):
    return [m.msg for m in fmu.log_queue if m.status.name == "error"]


def test_every_entry_point_of_pythonfmu_is_guarded():
    from rpo.fmus.rpo_controller_fmu import RpoController

    for name in ENTRY_POINTS:
        assert getattr(getattr(RpoController, name), "_rpo_guarded", False), name


def test_a_getter_that_raises_logs_and_returns_placeholders_of_the_right_length():
    fmu = _controller()
    string_vr = next(vr for vr, v in fmu.vars.items() if type(v).__name__ != "Real")
    real_vr = next(vr for vr, v in fmu.vars.items() if type(v).__name__ == "Real")
    # pythonfmu's own get_real raises TypeError for a value reference of another type
    values = fmu.get_real([real_vr, string_vr, real_vr])
    assert len(values) == 3 and all(math.isnan(v) for v in values)
    (message,) = _errors(fmu)
    assert message.startswith("ctl: fmi2GetReal failed: TypeError:")
    # the instance is now refused: the next step answers False (fmi2Discard) with the same message
    assert fmu.do_step(0.0, 0.1) is False
    assert _errors(fmu)[-1] == message


def test_an_unexpected_exception_in_a_step_is_logged_with_the_time(monkeypatch):
    fmu = _controller()

    def broken(t, dt, u):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(fmu.block, "step", broken)
    assert fmu.do_step(2.5, 0.1) is False
    assert _errors(fmu) == ["ctl at t=2.5 s: fmi2DoStep failed: ZeroDivisionError: float division by zero"]


def test_an_interruption_inside_the_fmu_is_logged_as_one(monkeypatch):
    fmu = _controller()

    def interrupted(t, dt, u):
        raise KeyboardInterrupt

    monkeypatch.setattr(fmu.block, "step", interrupted)
    assert fmu.do_step(0.0, 0.1) is False
    assert "interrupted (KeyboardInterrupt) during fmi2DoStep" in _errors(fmu)[-1]


@pytest.mark.parametrize("getter, placeholder", [("get_integer", 0), ("get_boolean", False), ("get_string", "")])
def test_placeholders_keep_the_type_the_wrapper_converts(getter, placeholder):
    fmu = _controller()
    assert getattr(fmu, getter)([10**6, 10**6 + 1]) == [placeholder, placeholder]  # unknown vrs: KeyError
    assert len(_errors(fmu)) == 1

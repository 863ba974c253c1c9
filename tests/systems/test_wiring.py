"""The shared connections of rpo.systems.wiring, on a recorder standing in for a system."""

from __future__ import annotations

from rpo.systems.wiring import connect_estimate_feedback, connect_truth_feedback, connect_vision

LOOP = [("dynamics.omega_gyro_C", "controller.omega_IC_C"), ("controller.F_C", "dynamics.F_C"),
        ("controller.T_C", "dynamics.T_C")]


class _Recorder:
    def __init__(self) -> None:
        self.connections: list[tuple[str, str]] = []

    def connect(self, src: str, dst: str) -> None:
        self.connections.append((src, dst))


def _wired(connect, **kw) -> list[tuple[str, str]]:
    s = _Recorder()
    connect(s, **kw)
    return s.connections


def test_truth_feedback_feeds_the_true_state_then_closes_the_loop():
    state = [(f"dynamics.{n}", f"controller.{n}") for n in ("r_CT_C", "v_TC_C", "q_TC", "omega_IT_T")]
    assert _wired(connect_truth_feedback) == state + LOOP


def test_estimate_feedback_feeds_the_estimates_and_their_validity():
    wired = _wired(connect_estimate_feedback)
    assert wired[:5] == [("estimator.r_CT_C_est", "controller.r_CT_C"), ("estimator.v_TC_C_est", "controller.v_TC_C"),
                         ("estimator.q_TC_est", "controller.q_TC"),
                         ("estimator.omega_IT_T_est", "controller.omega_IT_T"),
                         ("estimator.est_valid", "controller.est_valid")]
    assert wired[5:] == LOOP
    assert not any(src.startswith("dynamics.") and dst.startswith("controller.") and dst != "controller.omega_IC_C"
                   for src, dst in wired)  # no truth leaks into the vision loop's controller


def test_vision_wiring_options_leave_out_the_camera_inputs_and_the_thrust():
    full = _wired(connect_vision)
    assert ("dynamics.F_applied_C", "estimator.F_C") in full
    assert {d for _, d in full if d.startswith("camera.")} == {"camera.r_CT_C", "camera.q_TC", "camera.sun_C"}
    replay = _wired(connect_vision, camera_inputs=False, applied_thrust=False)
    assert not any(d.startswith("camera.") for _, d in replay)
    assert ("dynamics.F_applied_C", "estimator.F_C") not in replay
    assert set(replay) == set(full) - {(s, d) for s, d in full if d.startswith("camera.") or d == "estimator.F_C"}

"""The connections every vision or control system makes, in one place.

The shipped ``.ssd`` builders (:mod:`rpo.systems.library`,
:mod:`rpo.systems.nutating`), the in-process twin of a report and the
in-process test systems wire their components the same way: each function
here takes anything with a ``connect("a.port", "b.port")`` method (a
``SystemStructure`` or an in-process ``BlockSystem``), so an FMU system and
its plain-block run cannot drift apart. Components are named ``dynamics``,
``camera``, ``estimator`` and ``controller``.
"""

from __future__ import annotations

from typing import Protocol

#: The relative state the controller reads: true (from the dynamics) or estimated.
FEEDBACK = ("r_CT_C", "v_TC_C", "q_TC", "omega_IT_T")


class _Connectable(Protocol):
    def connect(self, src: str, dst: str) -> None: ...


def connect_vision(s: _Connectable, *, camera_inputs: bool = True, applied_thrust: bool = True) -> None:
    """Plant -> camera -> estimator, and the plant's attitude and gyro to the estimator.

    Parameters
    ----------
    s : SystemStructure or BlockSystem
        The system, with ``dynamics``, ``camera`` and ``estimator`` components.
    camera_inputs : bool
        Connect the plant's pose and Sun direction to the camera (a replay
        camera has no such inputs).
    applied_thrust : bool
        Connect the thrust actually applied (known to the chaser) to the
        estimator's ``F_C``; left unconnected it is zero.
    """
    if camera_inputs:
        for name in ("r_CT_C", "q_TC", "sun_C"):
            s.connect(f"dynamics.{name}", f"camera.{name}")
    for name in ("img_left", "img_right", "frame_count", "t_capture"):
        s.connect(f"camera.{name}", f"estimator.{name}")
    for name in ("q_CI", "q_HI", "omega_gyro_C"):
        s.connect(f"dynamics.{name}", f"estimator.{name}")
    if applied_thrust:
        s.connect("dynamics.F_applied_C", "estimator.F_C")


def connect_estimate_feedback(s: _Connectable) -> None:
    """The estimator's state and validity into the controller, the loop closed on the plant.

    Parameters
    ----------
    s : SystemStructure or BlockSystem
        The system, with ``dynamics``, ``estimator`` and ``controller`` components.
    """
    for name in FEEDBACK:
        s.connect(f"estimator.{name}_est", f"controller.{name}")
    s.connect("estimator.est_valid", "controller.est_valid")
    _close_control_loop(s)


def connect_truth_feedback(s: _Connectable) -> None:
    """The plant's true state into the controller (the design switch), the loop closed.

    Parameters
    ----------
    s : SystemStructure or BlockSystem
        The system, with ``dynamics`` and ``controller`` components.
    """
    for name in FEEDBACK:
        s.connect(f"dynamics.{name}", f"controller.{name}")
    _close_control_loop(s)


def _close_control_loop(s: _Connectable) -> None:
    """Gyro rate into the controller, its force and torque back into the plant.

    Parameters
    ----------
    s : SystemStructure or BlockSystem
        The system, with ``dynamics`` and ``controller`` components.
    """
    s.connect("dynamics.omega_gyro_C", "controller.omega_IC_C")
    for name in ("F_C", "T_C"):
        s.connect(f"controller.{name}", f"dynamics.{name}")

"""Summary and figure of the truth loop (dynamics + controller on true states).

The control-design loop: how well guidance is tracked without vision, the
boresight error θ_LOS, and the Δv the thrusters spend. Δv is the sum of the
six thrusters' impulses over the chaser mass, ∫ Σ_k F_thr,k dt / m_C (what
the propellant pays for; opposite thrusters do not cancel), from the
controller's per-step mean thruster forces.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rpo.systems.reports.common import figure, save_figure, timing_rows, vector, write_summary
from rpo.systems.reports.relative import SETTLE_S, chaser_in_T

AXES_T = ("X_T", "Y_T", "Z_T")


def truth_loop_series(structure, s: np.ndarray) -> dict[str, np.ndarray]:
    """Tracking error, θ_LOS and cumulative Δv over a run.

    Parameters
    ----------
    structure : SystemStructure
        The system run: its controller's ``m_C`` [kg] (default 3.59 kg).
    s : structured ndarray
        Recorded results with the dynamics' pose and the controller's
        ``r_req_T``, ``theta_LOS`` and ``F_thr[1..6]``.

    Returns
    -------
    dict
        ``t`` (N,) [s]; ``err_T`` (N, 3), chaser minus reference in {T} [m];
        ``theta_LOS_deg`` (N,) [deg]; ``dv`` (N,), cumulative Δv [m/s].
    """
    t = s["time"]
    m_C = float(structure.component("controller").params.get("m_C", 3.59))
    F = vector(s, "controller.F_thr", 6).sum(axis=1)
    # each recorded mean force held over the interval that ends at its sample
    dv = np.concatenate([[0.0], np.cumsum(F[1:] * np.diff(t))]) / m_C
    return {"t": t, "err_T": chaser_in_T(s) - vector(s, "controller.r_req_T"),
            "theta_LOS_deg": np.degrees(s["controller.theta_LOS"]), "dv": dv}


def truth_loop_report(structure, result, out_dir: Path, observers=()) -> None:
    """Write ``summary.txt``/``.json`` and ``truth_loop.png`` into ``out_dir``.

    Parameters
    ----------
    structure : SystemStructure
        The system run: its controller's ``m_C`` gives the Δv.
    result : RunResult
        The run: ``samples`` with the columns of :func:`truth_loop_series`,
        ``wall_time`` and ``real_time_factor``.
    out_dir : Path
        Where the summary and ``truth_loop.png`` go.
    observers : sequence, optional
        The run's observers (unused: the report reads only the results).

    Raises
    ------
    ValueError
        A column the report reads was not recorded.
    """
    s = result.samples
    need = ("dynamics.r_CT_C[1]", "dynamics.q_TC[1]", "controller.r_req_T[1]", "controller.theta_LOS",
            "controller.F_thr[1]")
    missing = [c for c in need if c not in s.dtype.names]
    if missing:
        raise ValueError(f"columns {missing} not recorded (record them, or run with report=False)")
    e = truth_loop_series(structure, s)
    settle = SETTLE_S if e["t"][-1] > 2 * SETTLE_S else 0.0  # a short run: judge all of it
    after = e["t"] >= settle
    err = e["err_T"][after]
    a = f"after {settle:.0f} s"  # the keys stay fixed; judged_after says from when
    write_summary(out_dir, "truth loop: dynamics + controller on true states", {
        "simulated_time": ("simulated [s]", float(e["t"][-1])),
        "judged_after": ("errors judged after [s]", settle),
        "tracking_error_max_abs_T": (f"tracking error {a}, max |X_T|,|Y_T|,|Z_T| [m]",
                                     np.abs(err).max(axis=0).tolist()),
        "tracking_error_rms_T": (f"tracking error {a}, RMS X_T,Y_T,Z_T [m]",
                                 np.sqrt((err ** 2).mean(axis=0)).tolist()),
        "tracking_error_norm_max": (f"max |tracking error| {a} [m]", float(np.linalg.norm(err, axis=1).max())),
        "theta_los_max": ("theta_LOS max over the run [deg]", float(np.nanmax(e["theta_LOS_deg"]))),
        "theta_los_max_after": (f"theta_LOS max {a} [deg]", float(np.nanmax(e["theta_LOS_deg"][after]))),
        "delta_v": ("delta-v of the thrusters [m/s]", float(e["dv"][-1])),
        **timing_rows(result),
    })
    _figure(e, settle, out_dir / "truth_loop.png")


def _figure(e, settle: float, path: Path) -> None:
    plt = figure()
    fig, (ax_e, ax_los, ax_dv) = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    for i, name in enumerate(AXES_T):
        ax_e.plot(e["t"], 100.0 * e["err_T"][:, i], lw=1, label=name)
    ax_e.set_ylabel("chaser - reference [cm]")
    ax_e.set_title("tracking error vs the guidance reference, in {T}", fontsize=9)
    ax_los.plot(e["t"], e["theta_LOS_deg"], "C4")
    ax_los.set_ylabel("θ_LOS [deg]"), ax_los.set_ylim(bottom=0)
    ax_los.set_title("boresight to target direction (eq. 15)", fontsize=9)
    ax_dv.plot(e["t"], 1000.0 * e["dv"], "k")
    ax_dv.set_ylabel("cumulative Δv [mm/s]"), ax_dv.set_xlabel("time [s]")
    ax_dv.set_title(f"thruster Δv, total {1000.0 * e['dv'][-1]:.1f} mm/s", fontsize=9)
    for ax in (ax_e, ax_los, ax_dv):
        ax.grid(True)
        if settle > 0:
            ax.axvline(settle, c="0.5", ls=":", lw=1)
    ax_e.legend(loc="upper right", fontsize=8, ncol=3)
    fig.suptitle("truth loop: dynamics + controller on true states (no vision)", fontsize=11)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)

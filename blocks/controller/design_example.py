"""The worked example of the control design, as a script.

``python -m rpo.blocks.controller.design_example`` prints the scenario's
gains, poles, margins and settling times (linear design from ``design.py``,
simulated with the dynamics block by ``design_sim.py``) and writes
``docs/img/control_design_step.png`` (step responses) and
``docs/img/control_design_loops.png`` (``|L|``, ``|S|``, ``|T|``). It sits above both modules so that
neither imports the other back. See docs/control-design.md.
"""

from __future__ import annotations

from pathlib import Path

import control
import numpy as np

from rpo.blocks.controller.design import N_DESIGN, analyse, attitude_loop, position_loop, worked_example
from rpo.blocks.controller.design_sim import simulate_offset

DEFAULT_PNG = Path(__file__).resolve().parents[2] / "docs" / "img" / "control_design_step.png"


def main(out_png: Path | None = None) -> dict:
    """Print the worked example and write its step-response plot.

    Parameters
    ----------
    out_png : Path, optional
        Where the plot goes (default ``docs/img/control_design_step.png``).

    Returns
    -------
    dict
        The controller parameters of the worked example.
    """
    n = N_DESIGN
    params = worked_example()
    res = analyse(params, n)
    print("controller parameters (scenario):", {k: v for k, v in params.items()})
    print(f"mean motion n = {n:.6g} rad/s")
    print("position poles [1/s]:", np.round(res["pos_poles"], 5))
    print("position poles, ZOH at 0.1 s, as s [1/s]:", np.round(res["pos_poles_discrete_as_s"], 5))
    print("attitude poles [1/s]:", np.round(res["att_poles"], 5))
    for name in ("pos_margins", "att_margins"):
        for axis, (gm, pm, wc) in zip("xyz", res[name]):
            # gm < 1: the phase crosses -180 deg only below the crossover (double
            # integrator / CW radial instability): the gain may be *lowered* by gm
            # and raised without bound.
            low = "no -180 deg crossing" if not np.isfinite(gm) else f"gain may fall to {gm:.2g}x"
            print(f"{name} {axis}: {low}, rise without limit; phase margin {pm:.1f} deg "
                  f"at {wc:.3g} rad/s (delay margin {np.radians(pm) / wc:.2f} s)")
    sim_p, sim_a = simulate_offset(params, "position"), simulate_offset(params, "attitude")
    print(f"position 2% settling: linear {res['pos_settling_s']:.1f} s, simulated {sim_p['settling_s']:.1f} s")
    print(f"attitude 2% settling: linear {res['att_settling_s']:.1f} s, simulated {sim_a['settling_s']:.1f} s")
    out_png = Path(out_png or DEFAULT_PNG)
    plot_steps(res, sim_p, sim_a, out_png)
    loops_png = out_png.with_name(out_png.stem.replace("_step", "") + "_loops.png")
    plot_loops(params, n, loops_png)
    print("wrote", out_png, loops_png)
    return params


def plot_steps(res: dict, sim_p: dict, sim_a: dict, out_png: Path) -> None:
    """Linear vs simulated step responses, position and attitude, as a PNG.

    Parameters
    ----------
    res : dict
        :func:`~rpo.blocks.controller.design.analyse` output (``pos_cl``, ``att_cl``).
    sim_p, sim_a : dict
        :func:`~rpo.blocks.controller.design_sim.simulate_offset` output for
        ``"position"`` (error [m]) and ``"attitude"`` (LOS angle [rad]).
    out_png : Path
        The file written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    t = np.arange(0.0, 200.0, 0.1)
    lin = control.initial_response(res["pos_cl"], T=t, X0=[0, 0, 0.5, 0, 0, 0])
    ax[0].plot(lin.time, lin.outputs[2], label="linear CW + PD (python-control)")
    ax[0].plot(sim_p["t"], sim_p["err"], "--", label="DynamicsBlock + ControllerBlock")
    ax[0].set(xlabel="t [s]", ylabel="z error [m]", title=f"position, settling {sim_p['settling_s']:.0f} s")
    t = np.arange(0.0, 60.0, 0.1)
    lin = control.initial_response(res["att_cl"], T=t, X0=[0.02, 0, 0, 0, 0, 0])
    ax[1].plot(lin.time, np.degrees(lin.outputs[0]), label="linear rigid body + PD")
    ax[1].plot(sim_a["t"], np.degrees(sim_a["err"]), "--", label="DynamicsBlock + ControllerBlock")
    ax[1].set(xlabel="t [s]", ylabel="LOS angle [deg]", title=f"attitude, settling {sim_a['settling_s']:.0f} s")
    for a in ax:
        a.grid(True)
        a.legend()
    fig.tight_layout()
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)


def plot_loops(params: dict, n: float, out_png: Path) -> None:
    """``|L|``, ``|S|`` and ``|T|`` of the position (Z) and attitude (X) loops, as a PNG.

    Parameters
    ----------
    params : dict
        ControllerBlock parameters.
    n : float
        Mean motion [rad/s].
    out_png : Path
        The file written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w = np.logspace(-4, 1, 500)  # [rad/s]: below the orbit rate to well above the attitude crossover
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    for a, tf, title in ((ax[0], position_loop(params, n, "z"), "position loop, F_z (orbit normal)"),
                         (ax[1], attitude_loop(params, "x"), "attitude loop, T_x")):
        for sys, style in ((tf.L, "-"), (tf.S, "--"), (tf.T, ":")):
            a.semilogx(w, 20 * np.log10(np.abs(sys(1j * w))), style, label=sys.name)
        wc = control.margin(tf.L)[3]
        a.axvline(wc, color="grey", lw=0.8)
        a.text(wc * 1.15, 40, f"crossover\n{wc:.3g} rad/s", fontsize=8)
        a.set(xlabel="frequency [rad/s]", title=title, ylim=(-60, 80))
        a.grid(True, which="both", alpha=0.3)
        a.legend(loc="lower left")
    ax[0].set_ylabel("magnitude [dB]")
    fig.tight_layout()
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()

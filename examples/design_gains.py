"""Design controller gains with python-control and fly them in the truth loop.

Requirements (2 % settling time of a small position error and of a small
pointing error) give the sliding-mode gains by the design rule of
docs/control-design.md (a double pole at -p, 85 % of the thrusters and
wheels); python-control predicts the linear loop (poles, settling, phase
margin, delay margin, bandwidth of T); two truth-loop runs through the Python API,
from a 0.5 m offset along the orbit normal and from a 0.02 rad turn about X_C,
give the simulated settling. The target is the scenario's, inertially fixed.

    python examples/design_gains.py                                   # 60 s and 20 s: the scenario's gains
    python examples/design_gains.py --settling-pos 40 --settling-att 15 --stop-time 100
"""

from __future__ import annotations

import argparse

import control
import numpy as np

import rpo
from rpo.blocks.controller import design

M_C, I_C = 3.59, (0.040, 0.035, 0.045)  # chaser mass [kg] and inertia [kg m^2], paper Table 2
F_MAX, T_MAX = 0.05, 5e-3  # thruster force per axis [N], wheel torque [N m]
STATION = [0.0, 18.0, 0.0]  # station-keeping point in {T} [m]
DZ, DPHI = 0.5, 0.02  # initial offsets: position along Z [m], attitude about X_C [rad]


def design_gains(settling_pos: float, settling_att: float) -> dict:
    """Controller parameters meeting the two settling times [s]."""
    params = {"m_C": M_C, "I_C": list(I_C)}
    params.update(design.design_position_gains(settling_pos, F_MAX, M_C))
    params.update(design.design_attitude_gains(settling_att, T_MAX, I_C))
    return params


def predict(params: dict) -> dict:
    """Linear predictions per loop: settling [s], phase and delay margins, bandwidth of T."""
    res = design.analyse(params, design.N_DESIGN)
    out = {}
    for loop, tf, margins, settling in (
            ("position z", design.position_loop(params, axis="z"), res["pos_margins"][2], res["pos_settling_s"]),
            ("attitude x", design.attitude_loop(params, axis="x"), res["att_margins"][0], res["att_settling_s"])):
        _, pm, wc = margins
        # the delay that uses up the phase margin at crossover; T's -3 dB bandwidth is how fast the loop follows
        out[loop] = {"settling_s": settling, "pm_deg": pm, "delay_s": np.radians(pm) / wc,
                     "bw": float(control.bandwidth(tf.T))}
    return out


def fly(params: dict, stop_time: float) -> dict:
    """Simulated 2 % settling [s] of both offsets (NaN: not settled by ``stop_time``)."""
    gains = {f"controller.{k}": v for k, v in params.items() if k not in ("m_C", "I_C")}
    hold = {"controller.wp_n": 1, "controller.wp_r_T": STATION * 8}  # a fixed reference: no manoeuvre
    runs = {"position z": ({"dynamics.r_TC_H0": [0.0, 18.0, DZ]}, "dynamics.r_TC_H[3]"),
            "attitude x": ({"dynamics.q_CT0": [np.sin(DPHI / 2), 0.0, 0.0, np.cos(DPHI / 2)]}, "controller.theta_LOS")}
    out = {}
    for loop, (offset, name) in runs.items():
        result = rpo.run("truth_loop", stop_time=stop_time, set={**gains, **hold, **offset}, record=[name],
                         report=False)
        t, err = result.time, result.column(name)
        settled = abs(err[-1]) <= 0.02 * abs(err[0])
        settling = design.settling_time(t, err) if settled else float("nan")
        out[loop] = {"settling_s": settling, "wall_s": result.wall_time}
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--settling-pos", type=float, default=60.0, help="position 2 %% settling requirement [s]")
    parser.add_argument("--settling-att", type=float, default=20.0, help="attitude 2 %% settling requirement [s]")
    parser.add_argument("--stop-time", type=float, default=120.0, help="simulated time per run [s]")
    args = parser.parse_args(argv)
    params = design_gains(args.settling_pos, args.settling_att)
    print("gains:", ", ".join(f"{k}={v:.4g}" for k, v in params.items() if k not in ("m_C", "I_C")))
    linear, flown = predict(params), fly(params, args.stop_time)
    print(f"{'loop':<12}{'required [s]':>14}{'predicted [s]':>15}{'simulated [s]':>15}{'PM [deg]':>10}"
          f"{'delay margin [s]':>18}{'T bandwidth [rad/s]':>21}")
    for loop, required in (("position z", args.settling_pos), ("attitude x", args.settling_att)):
        lin, sim = linear[loop], flown[loop]
        print(f"{loop:<12}{required:>14.1f}{lin['settling_s']:>15.1f}{sim['settling_s']:>15.1f}"
              f"{lin['pm_deg']:>10.1f}{lin['delay_s']:>18.2f}{lin['bw']:>21.3f}")
    print(f"wall time of the two runs: {sum(r['wall_s'] for r in flown.values()):.1f} s")


if __name__ == "__main__":
    main()

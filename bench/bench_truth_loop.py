"""Truth-feedback closed loop of the full ~1000 s manoeuvre: wall time and real-time factor.

    python bench/bench_truth_loop.py [--no-fmu]

1. Plain blocks: DynamicsBlock + ControllerBlock at 0.1 s (Gauss-Seidel:
   dynamics, then controller), 10 000 steps. The baseline.
2. The same loop through the FMUs (rpo_dynamics_fmu, rpo_controller_fmu) in
   the project's master (``rpo.systems.master.run.simulate_system``), if present.

Prints wall time, real-time factor, the cost of each block per step, the
tracking figures (station keeping, transfers, LOS angle), the FMU/plain ratio
and the largest difference between the two trajectories.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from rpo.blocks.controller import ControllerBlock  # noqa: E402
from rpo.blocks.dynamics import DynamicsBlock  # noqa: E402
from rpo.blocks.frames import dcm  # noqa: E402

DT, T_END = 0.1, 1000.0
R0_H = [0.3, 18.2, -0.2]  # a small initial error (0.4 m) to show the settling


def plain_loop() -> dict:
    """The baseline: plain Python blocks."""
    dyn = DynamicsBlock({"r_TC_H0": R0_H})
    ctl = ControllerBlock()
    wall0 = time.perf_counter()
    y = dyn.initialize(0.0, {"F_C": np.zeros(3), "T_C": np.zeros(3)})
    c = ctl.initialize(0.0, y)
    n = int(round(T_END / DT))
    t_dyn = t_ctl = 0.0
    rec = {"t": [0.0], "r_TC_H": [y["r_TC_H"]], "err": [0.0], "theta": [c["theta_LOS"]]}
    for i in range(n):
        a = time.perf_counter()
        y = dyn.step(i * DT, DT, {"F_C": c["F_C"], "T_C": c["T_C"]})
        b = time.perf_counter()
        c = ctl.step(i * DT, DT, y)
        t_dyn += b - a
        t_ctl += time.perf_counter() - b
        rec["t"].append((i + 1) * DT)
        rec["r_TC_H"].append(y["r_TC_H"])
        rec["err"].append(np.linalg.norm(dcm(y["q_TC"]) @ -y["r_CT_C"] - c["r_req_T"]))
        rec["theta"].append(c["theta_LOS"])
    wall = time.perf_counter() - wall0
    out = {k: np.array(v) for k, v in rec.items()}
    out.update(wall=wall, us_dyn=t_dyn / n * 1e6, us_ctl=t_ctl / n * 1e6)
    return out


def fmu_loop(build_dir: Path) -> dict | None:
    """The same loop through the FMUs in the project's master; None if it is absent."""
    try:
        from rpo.systems.master.options import RunOptions
        from rpo.systems.master.run import simulate_system
        from rpo.systems.structure import SystemStructure
    except ImportError:
        print("systems.master.run not available: FMU loop skipped")
        return None
    from rpo.fmus.build import FMU_DIR, build_fmu

    b0 = time.perf_counter()
    dyn_fmu = build_fmu(FMU_DIR / "rpo_dynamics_fmu.py", build_dir)
    ctl_fmu = build_fmu(FMU_DIR / "rpo_controller_fmu.py", build_dir)
    build_s = time.perf_counter() - b0
    s = SystemStructure("truth_loop", base_step=DT, stop_time=T_END)
    s.add("dynamics", dyn_fmu, DT, **{f"r_TC_H0[{i + 1}]": v for i, v in enumerate(R0_H)})
    s.add("controller", ctl_fmu, DT)
    for name in ("r_CT_C", "v_TC_C", "q_TC", "omega_IT_T", "omega_IC_C"):
        s.connect(f"dynamics.{name}", f"controller.{name}")
    for name in ("F_C", "T_C"):
        s.connect(f"controller.{name}", f"dynamics.{name}")
    res = simulate_system(s, RunOptions(stop_time=T_END, record=["dynamics.r_TC_H", "controller.theta_LOS",
                                                          "controller.r_e_C"]))
    smp = res.samples
    r_H = np.column_stack([smp[f"dynamics.r_TC_H[{i}]"] for i in (1, 2, 3)])
    r_e = np.column_stack([smp[f"controller.r_e_C[{i}]"] for i in (1, 2, 3)])
    return {"t": smp["time"], "r_TC_H": r_H, "err": np.linalg.norm(r_e, axis=1),
            "theta": smp["controller.theta_LOS"], "wall": res.wall_time, "build_s": build_s,
            "cpu": res.cpu_time}


def summary(name: str, rec: dict) -> None:
    t, err, th = rec["t"], rec["err"], np.degrees(rec["theta"])
    hold = ((t >= 100) & (t <= 200)) | (t >= 950)
    moving = ((t >= 200) & (t <= 500)) | ((t >= 700) & (t <= 900))
    print(f"{name}: wall {rec['wall']:.2f} s for {T_END:.0f} s simulated, real-time factor {T_END / rec['wall']:.0f}x")
    print(f"  station keeping max error {err[hold].max() * 100:.2f} cm, transfers max error "
          f"{err[moving].max() * 100:.2f} cm, LOS angle max after 100 s {th[t >= 100].max():.3f} deg")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-fmu", action="store_true", help="only the plain-block baseline")
    args = ap.parse_args()
    base = plain_loop()
    summary("plain blocks", base)
    print(f"  per step: dynamics {base['us_dyn']:.0f} us, controller {base['us_ctl']:.0f} us")
    if args.no_fmu:
        return
    with tempfile.TemporaryDirectory() as tmp:
        fmu = fmu_loop(Path(tmp))
    if fmu is None:
        return
    summary("FMUs in systems.master", fmu)
    print(f"  FMU build {fmu['build_s']:.1f} s (not in the wall time); master CPU per component: "
          + ", ".join(f"{k} {v:.2f} s" for k, v in fmu["cpu"].items()))
    print(f"  ratio FMU / plain wall time: {fmu['wall'] / base['wall']:.2f}")
    k = min(len(fmu["t"]), len(base["t"]))
    dr = np.abs(fmu["r_TC_H"][:k] - base["r_TC_H"][:k]).max()
    print(f"  largest |r_TC_H(FMU) - r_TC_H(plain)| over the run: {dr:.3g} m")


if __name__ == "__main__":
    main()

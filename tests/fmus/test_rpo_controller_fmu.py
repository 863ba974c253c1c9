"""The controller FMU: in-process checks and a built, validated .fmu under FMPy."""

import numpy as np
import pytest

from rpo.blocks.controller import ControllerBlock

FMU_SCRIPT = "rpo_controller_fmu.py"


@pytest.fixture(scope="module")
def controller_fmu(fmu_dir):
    from rpo.fmus.build import FMU_DIR, build_fmu

    return build_fmu(FMU_DIR / FMU_SCRIPT, fmu_dir)


def test_in_process_variables_and_nan_tolerance():
    from rpo.fmus.rpo_controller_fmu import RpoController

    fmu = RpoController(instance_name="ctl", resources=".")
    names = set(fmu.variable_names())
    for n in ("r_CT_C[1]", "q_TC[4]", "est_valid", "F_C[3]", "theta_LOS", "S_a[2]", "k_p", "wp_r_T[24]"):
        assert n in names
    fmu.setup_experiment(0.0, None, None)
    fmu.exit_initialization_mode()
    fmu.set_value("r_CT_C[1]", float("nan"))
    assert fmu.do_step(0.0, 0.1) is True  # NaN estimate: coast, not an FMI error
    assert fmu.value("safe_mode") is True
    assert all(np.isfinite(fmu.value(f"F_C[{i}]")) for i in (1, 2, 3))


@pytest.mark.fmu
def test_built_fmu_validates(controller_fmu):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(controller_fmu)) == []


@pytest.mark.fmu
def test_built_fmu_runs_alone_like_the_block(controller_fmu):
    from fmpy import simulate_fmu

    # chaser 1 m above its reference, attitude aligned: constant inputs, 2 s at 0.1 s
    start = {"r_CT_C[3]": -1.0, "k_p": 0.05}
    res = simulate_fmu(str(controller_fmu), start_time=0.0, stop_time=2.0, step_size=0.1,
                       start_values=start, output=["F_C[3]", "theta_LOS", "S_p[3]", "safe_mode"])
    block = ControllerBlock().step(1.9, 0.1, {"r_CT_C": np.array([0.0, -18.0, -1.0])})
    assert res["F_C[3]"][-1] == pytest.approx(block["F_C"][2], rel=1e-12)
    assert res["S_p[3]"][-1] == pytest.approx(0.05, rel=1e-12)
    assert res["theta_LOS"][-1] == pytest.approx(np.arctan2(1.0, 18.0), rel=1e-12)
    assert not res["safe_mode"].any()


@pytest.mark.fmu
def test_built_fmu_bad_parameter_is_reported_by_name(controller_fmu, init_error):
    message = init_error(controller_fmu, eps_p=0.0)
    assert "eps_p must be > 0, got 0.0" in message and "fmi2ExitInitializationMode" in message


@pytest.mark.fmu
def test_truth_loop_through_the_master_matches_plain_blocks(controller_fmu, fmu_dir):
    """Dynamics FMU -> controller FMU -> dynamics FMU in systems.master, 60 s at 0.1 s."""
    master = pytest.importorskip("rpo.systems.master.run")
    from rpo.blocks.dynamics import DynamicsBlock
    from rpo.fmus.build import FMU_DIR, build_fmu
    from rpo.systems.master.options import RunOptions
    from rpo.systems.structure import SystemStructure

    dyn_fmu = build_fmu(FMU_DIR / "rpo_dynamics_fmu.py", fmu_dir)
    r0 = [0.3, 18.2, -0.2]
    s = SystemStructure("truth_loop", base_step=0.1, stop_time=60.0)
    s.add("dynamics", dyn_fmu, 0.1, **{f"r_TC_H0[{i + 1}]": v for i, v in enumerate(r0)})
    s.add("controller", controller_fmu, 0.1)
    for name in ("r_CT_C", "v_TC_C", "q_TC", "omega_IT_T", "omega_IC_C"):
        s.connect(f"dynamics.{name}", f"controller.{name}")
    for name in ("F_C", "T_C"):
        s.connect(f"controller.{name}", f"dynamics.{name}")
    res = master.simulate_system(s, RunOptions(stop_time=60.0, record=["dynamics.r_TC_H", "controller.F_C"]))
    r_fmu = np.column_stack([res.samples[f"dynamics.r_TC_H[{i}]"] for i in (1, 2, 3)])
    # the same loop in plain Python (Gauss-Seidel: dynamics first)
    dyn, ctl = DynamicsBlock({"r_TC_H0": r0}), ControllerBlock()
    y = dyn.initialize(0.0, {"F_C": np.zeros(3), "T_C": np.zeros(3)})
    c = ctl.initialize(0.0, y)
    for i in range(600):
        y = dyn.step(i * 0.1, 0.1, {"F_C": c["F_C"], "T_C": c["T_C"]})
        c = ctl.step(i * 0.1, 0.1, y)
    np.testing.assert_allclose(r_fmu[-1], y["r_TC_H"], atol=1e-9)
    assert np.linalg.norm(r_fmu[-1] - r_fmu[0]) > 0.1  # it moved towards the station

"""The dynamics FMU: in-process checks and a built, validated .fmu under FMPy."""

import numpy as np
import pytest

from rpo.blocks.dynamics import SPEC, DynamicsBlock

FMU_SCRIPT = "rpo_dynamics_fmu.py"
PARAMS = {"omega_IT_T0": [0.01, -0.02, 0.005], "r_TC_H0": [1.0, 18.0, -0.5], "j2_on": True,
          "gyro_seed": 7, "m_C": 4.0}
F_C = np.array([0.01, -0.02, 0.005])
T_C = np.array([1e-4, 0.0, -2e-4])


def _start_values():
    out = {}
    for name, value in {**PARAMS, "F_C": F_C, "T_C": T_C}.items():
        port = SPEC.port(name)
        vals = np.atleast_1d(value) if port.kind == "real" else [value]
        out.update({n: v.item() if hasattr(v, "item") else v for n, v in zip(port.fmi_names, vals)})
    return out


def _block_run(n, dt=0.1):
    b = DynamicsBlock(PARAMS)
    u = {"F_C": F_C, "T_C": T_C}
    outs = [b.initialize(0.0, u)]
    for k in range(n):
        outs.append(b.step(k * dt, dt, u))
    return outs


@pytest.fixture(scope="module")
def dynamics_fmu(fmu_dir):
    from rpo.fmus.build import FMU_DIR, build_fmu

    return build_fmu(FMU_DIR / FMU_SCRIPT, fmu_dir)


def test_in_process_variables_and_nan_input():
    from rpo.fmus.rpo_dynamics_fmu import RpoDynamics

    fmu = RpoDynamics(instance_name="dyn", resources=".")
    vrs = {v.name: v.value_reference for v in fmu.vars.values()}
    for n in ("F_C[1]", "T_C[3]", "r_TC_H[2]", "q_TC[4]", "omega_gyro_C[3]", "j2_on", "gyro_seed", "I_T[9]"):
        assert n in vrs
    fmu.setup_experiment(0.0, None, None)
    fmu.exit_initialization_mode()
    assert fmu.get_real([vrs["r_TC_H[2]"], vrs["r_CT_C[2]"]]) == pytest.approx([18.0, -18.0])
    assert fmu.do_step(0.0, 0.1) is True
    fmu.set_real([vrs["F_C[2]"]], [float("nan")])
    assert fmu.do_step(0.1, 0.1) is False  # logged, reported as fmi2Discard


@pytest.mark.fmu
def test_built_fmu_validates(dynamics_fmu):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(dynamics_fmu)) == []


@pytest.mark.fmu
def test_built_fmu_runs_alone_like_the_block(dynamics_fmu):
    from fmpy import simulate_fmu

    names = [n for p in SPEC.outputs for n in p.fmi_names]
    res = simulate_fmu(str(dynamics_fmu), start_time=0.0, stop_time=20.0, step_size=0.1, output_interval=0.1,
                       start_values=_start_values(), output=names)
    outs = _block_run(200)
    assert len(res) == len(outs)
    for p in SPEC.outputs:
        got = np.stack([res[n] for n in p.fmi_names], axis=1)
        ref = np.array([o[p.name] for o in outs])
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12, err_msg=p.name)
    assert res["h_wheels_C[1]"][-1] == pytest.approx(-1e-4 * 20.0, rel=1e-9)


@pytest.mark.fmu
def test_built_fmu_bad_parameter_is_reported_by_name(dynamics_fmu, init_error):
    message = init_error(dynamics_fmu, m_C=-1.0)
    assert "m_C must be > 0, got -1.0" in message and "fmi2ExitInitializationMode" in message

"""The estimator FMU: in-process checks, and a built, validated .fmu under FMPy
that gives the block's estimate from a rendered pair and flags bad images."""

from __future__ import annotations

import numpy as np
import pytest

from rpo.blocks.estimator.block import VisionEstimatorBlock
from rpo.renderer.block import CameraBlock

FMU_SCRIPT = "rpo_estimator_fmu.py"
POSE = {"r_CT_C": np.array([0.0, -18.0, 0.0]), "q_TC": np.array([0.0, 0.0, 0.0348995, 0.9993908]),
        "sun_C": np.array([0.2, 0.9, 0.3]) / np.linalg.norm([0.2, 0.9, 0.3])}
START = {"r_CT_C0[1]": 0.2, "r_CT_C0[2]": -18.3, "q_TC0[3]": 0.0, "q_TC0[4]": 1.0}


@pytest.fixture(scope="module")
def pair():
    y = CameraBlock().initialize(0.0, POSE)
    return y["img_left"], y["img_right"]


@pytest.fixture(scope="module")
def block_outputs(pair):
    params = {"r_CT_C0": [0.2, -18.3, 0.0], "q_TC0": [0.0, 0.0, 0.0, 1.0]}
    u = {"img_left": pair[0], "img_right": pair[1], "frame_count": 1, "t_capture": 0.0}
    return VisionEstimatorBlock(params).initialize(0.0, u)


@pytest.fixture(scope="module")
def estimator_fmu(fmu_dir):
    from rpo.fmus.build import FMU_DIR, build_fmu

    return build_fmu(FMU_DIR / FMU_SCRIPT, fmu_dir)


def test_in_process_matches_block_and_tolerates_nan(pair, block_outputs):
    from rpo.fmus.rpo_estimator_fmu import RpoEstimator

    fmu = RpoEstimator(instance_name="est", resources=".")
    for n in ("img_left", "frame_count", "q_CI[4]", "r_CT_C_est[3]", "P_diag[12]", "est_valid", "latency_s",
              "I_T[9]"):
        assert n in fmu.variable_names()
    for name, value in {"img_left": pair[0], "img_right": pair[1], "frame_count": 1, **START}.items():
        fmu.set_value(name, value)
    fmu.setup_experiment(0.0, None, None)
    fmu.exit_initialization_mode()
    got = np.array([fmu.value(f"r_CT_C_est[{i}]") for i in (1, 2, 3)])
    np.testing.assert_allclose(got, block_outputs["r_CT_C_est"], rtol=1e-12)
    # the first fix initialises: valid at once, labelled reliable once the next image confirms it
    assert fmu.value("est_valid") is True and fmu.value("meas_reliable") is False
    assert fmu.do_step(0.0, 0.5) is True  # the same pair: nothing new
    fmu.set_value("frame_count", 2)
    fmu.set_value("t_capture", 0.5)
    assert fmu.do_step(0.5, 0.5) is True
    assert fmu.value("meas_reliable") is True and fmu.value("images_processed") == 2
    fmu.set_value("q_CI[1]", float("nan"))
    fmu.set_value("frame_count", 3)
    fmu.set_value("t_capture", 1.0)
    assert fmu.do_step(1.0, 0.5) is True  # flagged, not an FMI error
    assert fmu.value("meas_reliable") is False and fmu.value("images_processed") == 3
    assert all(np.isfinite(fmu.value(f"r_CT_C_est[{i}]")) for i in (1, 2, 3))


@pytest.mark.fmu
def test_built_fmu_validates(estimator_fmu):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(estimator_fmu)) == []


@pytest.mark.fmu
def test_built_fmu_estimates_like_the_block_and_flags_corrupt_images(estimator_fmu, pair, block_outputs, tmp_path):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(estimator_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(estimator_fmu), tmp_path / "x"),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="est")
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr[k] for k in START], list(START.values()))
        fmu.setString([vr["img_left"], vr["img_right"]], list(pair))
        fmu.setInteger([vr["frame_count"]], [1])
        fmu.exitInitializationMode()
        r0 = fmu.getReal([vr[f"r_CT_C_est[{i}]"] for i in (1, 2, 3)])
        ok0 = fmu.getBoolean([vr["meas_reliable"], vr["est_valid"]])
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.5)  # the same pair
        fmu.setInteger([vr["frame_count"]], [2])
        fmu.setReal([vr["t_capture"]], [0.5])
        fmu.doStep(currentCommunicationPoint=0.5, communicationStepSize=0.5)
        ok_confirmed = fmu.getBoolean([vr["meas_reliable"]])
        fmu.setString([vr["img_left"]], ["%%% not an image"])
        fmu.setInteger([vr["frame_count"]], [3])
        fmu.setReal([vr["t_capture"]], [1.0])
        fmu.doStep(currentCommunicationPoint=1.0, communicationStepSize=0.5)  # raises on fmi2Discard/Error
        ok1 = fmu.getBoolean([vr["meas_reliable"]])
        n1 = fmu.getInteger([vr["images_processed"], vr["n_points"]])
        fmu.terminate()
    finally:
        # keep pythonfmu's library loaded (see tests/fmus/test_rpo_camera_fmu.py)
        fmu.fmi2FreeInstance(fmu.component)
    np.testing.assert_allclose(r0, block_outputs["r_CT_C_est"], rtol=1e-12)
    assert ok0 == [False, True]  # valid; labelled only once the second image confirms the first fix
    assert ok_confirmed == [True]
    assert ok1 == [False] and n1[0] == 3


@pytest.mark.fmu
def test_built_fmu_bad_parameter_is_reported_by_name(estimator_fmu, init_error):
    message = init_error(estimator_fmu, m_C=-1.0)
    assert "m_C must be > 0, got -1.0" in message and "fmi2ExitInitializationMode" in message

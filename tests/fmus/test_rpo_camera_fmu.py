"""Camera FMU: built .fmu through FMPy, images bit-exact against the block."""

import numpy as np
import pytest

from blocks.imagecodec import decode_image
from renderer.block import CameraBlock

pytestmark = pytest.mark.fmu

POSE0 = {"r_CT_C": [0.0, -18.0, 0.0], "q_TC": [0.0, 0.0, 0.0, 1.0], "sun_C": [0.3, 1.0, 0.5]}
POSE1 = {"r_CT_C": [0.5, -17.0, 1.0], "q_TC": [0.0, 0.0, 0.2588190451, 0.9659258263], "sun_C": [0.0, 1.0, 0.0]}


@pytest.fixture(scope="module")
def camera_fmu(tmp_path_factory):
    from fmus.build import REPO, build_fmu
    return build_fmu(REPO / "fmus" / "rpo_camera_fmu.py", tmp_path_factory.mktemp("fmu"))


def _set_pose(fmu, vr, pose):
    names = [f"{k}[{i + 1}]" for k, v in pose.items() for i in range(len(v))]
    fmu.setReal([vr[n] for n in names], [x for v in pose.values() for x in v])


def test_fmu_images_bit_exact_through_fmpy(camera_fmu, tmp_path):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(camera_fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(camera_fmu, tmp_path / "x"),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="cam")
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setInteger([vr["seed"]], [7])
        _set_pose(fmu, vr, POSE0)
        fmu.exitInitializationMode()
        img0 = fmu.getString([vr["img_left"], vr["img_right"]])
        assert fmu.getInteger([vr["frame_count"]]) == [1]
        _set_pose(fmu, vr, POSE1)
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=5.0)
        img1 = fmu.getString([vr["img_left"], vr["img_right"]])
        assert fmu.getInteger([vr["frame_count"]]) == [2]
        assert fmu.getReal([vr["t_capture"]]) == [0.0]
        assert fmu.getBoolean([vr["target_in_fov"]]) == [True]
        fmu.terminate()
    finally:
        # free the instance but keep pythonfmu's library loaded: FMPy's freeInstance() also
        # dlclose()s it, and a later garbage collection of the slave's reference cycles then
        # runs code of the unloaded library (segfault at interpreter exit, order-dependent)
        fmu.fmi2FreeInstance(fmu.component)
    assert isinstance(img0[0], bytes)  # FMPy returns bytes
    block = CameraBlock({"seed": 7})
    block.initialize(0.0, {k: np.array(v) for k, v in POSE0.items()})
    f0 = block.last_frame
    block.step(0.0, 5.0, {k: np.array(v) for k, v in POSE1.items()})
    f1 = block.last_frame
    for got, want in ((img0[0], f0.left), (img0[1], f0.right), (img1[0], f1.left), (img1[1], f1.right)):
        np.testing.assert_array_equal(decode_image(got), want)
    assert not np.array_equal(f0.left, f1.left)

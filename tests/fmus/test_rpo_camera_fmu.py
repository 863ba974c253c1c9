"""Camera FMU: built .fmu through FMPy, images bit-exact against the block.

The FMU runs in a child process: pythonfmu 0.7's String getter, called through
FMPy in the pytest process, leaves the interpreter so that a later garbage
collection may segfault (order-dependent, seen after all tests had passed).
The child writes what ``getString`` returned and leaves with ``os._exit``.
"""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from rpo.blocks.imagecodec import decode_image
from rpo.renderer.block import CameraBlock

pytestmark = pytest.mark.fmu

POSE0 = {"r_CT_C": [0.0, -18.0, 0.0], "q_TC": [0.0, 0.0, 0.0, 1.0], "sun_C": [0.3, 1.0, 0.5]}
POSE1 = {"r_CT_C": [0.5, -17.0, 1.0], "q_TC": [0.0, 0.0, 0.2588190451, 0.9659258263], "sun_C": [0.0, 1.0, 0.0]}

CHILD = textwrap.dedent('''
    import json, os, sys
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    fmu_path, out_dir, poses = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
    md = read_model_description(fmu_path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu_path, out_dir + "/x"),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="cam")
    def set_pose(pose):
        names = [f"{k}[{i + 1}]" for k, v in pose.items() for i in range(len(v))]
        fmu.setReal([vr[n] for n in names], [x for v in pose.values() for x in v])
    def snapshot():
        left, right = fmu.getString([vr["img_left"], vr["img_right"]])
        return {"left": left.decode(), "right": right.decode(),
                "frame_count": fmu.getInteger([vr["frame_count"]])[0],
                "t_capture": fmu.getReal([vr["t_capture"]])[0],
                "in_fov": bool(fmu.getBoolean([vr["target_in_fov"]])[0]), "type": type(left).__name__}
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setInteger([vr["seed"]], [7])
    set_pose(poses[0])
    fmu.exitInitializationMode()
    out = [snapshot()]
    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=5.0)  # keeps the t0 picture
    out.append(snapshot())
    set_pose(poses[1])
    fmu.doStep(currentCommunicationPoint=5.0, communicationStepSize=5.0)
    out.append(snapshot())
    fmu.terminate()
    with open(out_dir + "/out.json", "w") as fh:
        json.dump(out, fh)
    sys.stdout.flush()
    os._exit(0)
''')


@pytest.fixture(scope="module")
def camera_fmu(tmp_path_factory):
    from rpo.fmus.build import REPO, build_fmu
    return build_fmu(REPO / "fmus" / "rpo_camera_fmu.py", tmp_path_factory.mktemp("fmu"))


def test_fmu_images_bit_exact_through_fmpy(camera_fmu, tmp_path):
    import json
    proc = subprocess.run([sys.executable, "-c", CHILD, str(camera_fmu), str(tmp_path), json.dumps([POSE0, POSE1])],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads((tmp_path / "out.json").read_text())
    assert out[0]["type"] == "bytes"  # FMPy's getString returns bytes
    assert [o["frame_count"] for o in out] == [1, 1, 2]
    assert [o["t_capture"] for o in out] == [0.0, 0.0, 5.0]  # step [5, 10] captured at its start
    assert out[2]["in_fov"] is True
    assert out[1]["left"] == out[0]["left"]

    block = CameraBlock({"seed": 7})
    block.initialize(0.0, {k: np.array(v) for k, v in POSE0.items()})
    f0 = block.last_frame
    block.step(5.0, 5.0, {k: np.array(v) for k, v in POSE1.items()})
    f1 = block.last_frame
    for got, want in ((out[0]["left"], f0.left), (out[0]["right"], f0.right),
                      (out[2]["left"], f1.left), (out[2]["right"], f1.right)):
        np.testing.assert_array_equal(decode_image(got), want)
    assert not np.array_equal(f0.left, f1.left)

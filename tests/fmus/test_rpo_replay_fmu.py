"""Replay camera FMU: a built .fmu through FMPy publishes the folder's pairs bit for bit.

As for the camera FMU, FMPy's String getter runs in a child process
(``test_rpo_camera_fmu.py`` says why).
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import cv2
import numpy as np
import pytest

from rpo.blocks.imagecodec import decode_image

pytestmark = pytest.mark.fmu

CHILD = textwrap.dedent('''
    import json, os, sys
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    fmu_path, out_dir, folder = sys.argv[1], sys.argv[2], sys.argv[3]
    md = read_model_description(fmu_path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu_path, out_dir + "/x"),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="replay")
    def snapshot():
        left, right = fmu.getString([vr["img_left"], vr["img_right"]])
        return {"left": left.decode(), "right": right.decode(), "frame_count": fmu.getInteger([vr["frame_count"]])[0],
                "t_capture": fmu.getReal([vr["t_capture"]])[0], "r2": fmu.getReal([vr["r_CT_C[1]"]])[0]}
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setString([vr["folder"]], [folder])
    fmu.setString([vr["at_end"]], ["stop"])
    fmu.exitInitializationMode()
    out = [snapshot()]
    for t in (0.0, 5.0, 10.0):
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=5.0)
        out.append(snapshot())
    try:
        fmu.doStep(currentCommunicationPoint=15.0, communicationStepSize=5.0)
        out.append("stepped")
    except Exception as exc:
        out.append(type(exc).__name__)
    fmu.terminate()
    with open(out_dir + "/out.json", "w") as fh:
        json.dump(out, fh)
    sys.stdout.flush()
    os._exit(0)
''')


@pytest.fixture(scope="module")
def replay_fmu(tmp_path_factory):
    from rpo.fmus.build import REPO, build_fmu
    return build_fmu(REPO / "fmus" / "rpo_replay_fmu.py", tmp_path_factory.mktemp("fmu"))


def test_fmu_publishes_the_pairs_and_stops_after_the_last(replay_fmu, make_replay_folder, tmp_path):
    pairs = make_replay_folder(tmp_path / "rec", times=(0.0, 5.0, 10.0))
    proc = subprocess.run([sys.executable, "-c", CHILD, str(replay_fmu), str(tmp_path), str(tmp_path / "rec")],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads((tmp_path / "out.json").read_text())
    assert [o["frame_count"] for o in out[:4]] == [1, 1, 2, 3]
    assert [o["t_capture"] for o in out[:4]] == [0.0, 0.0, 5.0, 10.0]
    assert out[3]["r2"] == pytest.approx(0.3)  # the index's truth of frame 3
    for o, (left, right) in zip(out[1:4], pairs):
        np.testing.assert_array_equal(decode_image(o["left"]), left)
        np.testing.assert_array_equal(decode_image(o["right"]), right)
    assert out[4] == "FMICallException"  # at_end="stop": fmi2Discard after the last pair


def test_a_bad_folder_fails_initialisation_naming_the_file(replay_fmu, init_error, make_replay_folder, tmp_path):
    make_replay_folder(tmp_path / "rec")
    cv2.imwrite(str(tmp_path / "rec" / "left" / "000001.png"), np.zeros((48, 64), np.uint16))
    message = init_error(replay_fmu, folder=str(tmp_path / "rec"))
    assert "left/000001.png: uint16 image" in message and "\n" not in message.strip(), message
    assert "index.csv: index file not found" in init_error(replay_fmu, folder=str(tmp_path))

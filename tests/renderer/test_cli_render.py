"""``rpo render`` writes the pair and a depth PNG consistent with the geometry."""

import argparse

import cv2
import numpy as np
import pytest

from rpo.renderer.cli_render import add_parser, main


def test_render_writes_pair_and_depth(tmp_path):
    assert main(["--r-CT-C", "0", "-18", "0", "--q-TC", "0", "0", "0", "1", "--sun-C", "0.3", "1", "0.5",
                 "--out", str(tmp_path)]) == 0
    left = cv2.imread(str(tmp_path / "left.png"), cv2.IMREAD_UNCHANGED)
    right = cv2.imread(str(tmp_path / "right.png"), cv2.IMREAD_UNCHANGED)
    depth = cv2.imread(str(tmp_path / "depth.png"), cv2.IMREAD_UNCHANGED)
    assert left.shape == right.shape == depth.shape == (480, 640)
    assert left.dtype == np.uint8 and depth.dtype == np.uint16
    # image centre sees the +Y_T bus face, 18 - 1.25 = 16.75 m away
    assert depth[239, 319] == pytest.approx(16750, abs=1)
    assert depth[0, 0] == 0 and left[depth > 0].mean() > 40


def test_bad_input_exit_code_2(tmp_path, capsys):
    assert main(["--baseline", "-1", "--out", str(tmp_path)]) == 2
    assert "baseline" in capsys.readouterr().err


def test_add_parser_registers_render():
    parser = argparse.ArgumentParser(prog="rpo")
    add_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["render", "--sun-C", "1", "0", "0"])
    assert args.sun_C == [1.0, 0.0, 0.0] and callable(args.func)


def test_render_the_pose_of_a_scenario_time(tmp_path, capsys):
    # a results.csv as the master writes it: the pose at 10 s is 20 m straight ahead
    csv = tmp_path / "results.csv"
    names = ["time"] + [f"dynamics.r_CT_C[{i}]" for i in (1, 2, 3)] + [f"dynamics.q_TC[{i}]" for i in (1, 2, 3, 4)] \
        + [f"dynamics.sun_C[{i}]" for i in (1, 2, 3)]
    rows = [[0.0, 0, -18, 0, 0, 0, 0, 1, 0, 1, 0], [10.0, 0, -20, 0, 0, 0, 0, 1, 0, 1, 0]]
    csv.write_text(",".join(f'"{n}"' for n in names) + "\n" + "\n".join(",".join(map(str, r)) for r in rows) + "\n")
    assert main(["--results", str(csv), "--time", "9.0", "--out", str(tmp_path / "out")]) == 0
    depth = cv2.imread(str(tmp_path / "out" / "depth.png"), cv2.IMREAD_UNCHANGED)
    assert depth[239, 319] == pytest.approx(18750, abs=1)  # 20 - 1.25 m: the sample at 10 s was used
    assert main(["--results", str(csv), "--time", "99", "--out", str(tmp_path)]) == 2
    assert "outside the run" in capsys.readouterr().err

"""Report figures people read at a glance (issue 16.5), on synthetic results.

The results are written here with known answers (no FMU run): a chaser at
[0, 18, 0] m in {T} stepping up in Z_T, an estimate off by a known vector,
images every 5 s with every third one unreliable.
"""

from __future__ import annotations

import json
import types

import numpy as np
import pytest

from rpo.blocks.scene.rig import StereoRig
from rpo.systems.library import SYSTEMS
from rpo.systems.ssp import read_system

T_END, DT, CAPTURE = 200.0, 0.5, 5.0
EST_OFFSET_C = np.array([0.03, -0.02, 0.01])  # estimate minus truth in {C} [m]
F_X = 0.01  # constant +X thruster force [N] of the truth-loop test


def synthetic_samples() -> np.ndarray:
    """Recorded results of a 200 s manoeuvre-like run, every column the reports read."""
    t = np.arange(0.0, T_END + DT / 2, DT)
    n = t.size
    z = np.where(t < 100.0, 0.0, 2.0 * (t - 100.0) / 100.0)  # Z_T from 0 to 2 m over the second half
    cols = {"time": t}

    def put(name, values):
        for i, v in enumerate(np.atleast_2d(values).T if np.ndim(values) > 1 else [values], start=1):
            cols[f"{name}[{i}]"] = v * np.ones(n)

    # {T} and {C} aligned (q_TC = identity): r_CT_C = -r_TC_T
    r_T = np.column_stack([0.05 * np.sin(t / 30.0), 18.0 * np.ones(n), z])
    put("dynamics.r_CT_C", -r_T)
    put("dynamics.q_TC", np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)))
    put("dynamics.sun_C", np.tile([0.0, 1.0, 0.0], (n, 1)))
    put("controller.r_req_T", np.column_stack([np.zeros(n), 18.0 * np.ones(n), z]))
    put("controller.F_thr", np.tile([F_X, 0, 0, 0, 0, 0], (n, 1)))
    put("estimator.r_CT_C_est", -r_T + EST_OFFSET_C)
    q_est = np.tile([np.sin(np.radians(1.0) / 2), 0.0, 0.0, np.cos(np.radians(1.0) / 2)], (n, 1))  # 1 deg off
    put("estimator.q_TC_est", q_est)
    images = np.floor(t / CAPTURE + 1e-9)  # one image processed every 5 s, the first at t = 5 s
    cols["estimator.images_processed"] = images
    cols["estimator.meas_reliable"] = (images % 3 != 0).astype(float)  # images 3, 6, 9 ... unreliable
    cols["estimator.est_valid"] = (t >= CAPTURE).astype(float)
    cols["controller.theta_LOS"] = np.radians(0.1) * np.ones(n)
    cols["camera.frame_count"] = images + 1
    dtype = [(k, np.float64) for k in cols]
    return np.array(list(zip(*cols.values())), dtype=dtype)


def _result(samples):
    return types.SimpleNamespace(samples=samples, wall_time=1.0, real_time_factor=200.0, cpu_time={"dynamics": 0.1})


@pytest.fixture(scope="module")
def samples():
    return synthetic_samples()


@pytest.fixture(scope="module")
def proximity_structure():
    return read_system(SYSTEMS / "proximity.ssd")


def test_proximity_report_writes_every_file(samples, proximity_structure, tmp_path):
    from rpo.systems.reports.proximity import proximity_report

    proximity_report(proximity_structure, _result(samples), tmp_path)
    for name in ("summary.txt", "summary.json", "fig11_path_T.png", "fig12_xyz_T.png", "fig13_fov.png",
                 "fig15_estimate_vs_truth.png"):
        assert (tmp_path / name).stat().st_size > 0, name


def test_fig11_is_at_equal_scale(samples):
    from rpo.systems.reports.proximity import errors, fig11_figure

    fig = fig11_figure(errors(samples))
    ax3d, side = fig.axes[0], fig.axes[1]
    assert ax3d.get_aspect() == "equal"
    spans = [np.ptp(lim) for lim in (ax3d.get_xlim(), ax3d.get_ylim(), ax3d.get_zlim())]
    np.testing.assert_allclose(spans, spans[0], rtol=1e-9)  # a cube: X_T's 0.1 m is not blown up to 18 m
    assert spans[0] >= 18.0
    assert side.get_aspect() == 1.0
    assert (side.get_xlabel(), side.get_ylabel()) == ("Y_T [m]", "Z_T [m]")


def test_fig13_spans_the_whole_image_with_the_target_where_the_rig_projects_it(samples, proximity_structure):
    from rpo.systems.reports.proximity import fig13_figure

    fig = fig13_figure(samples, proximity_structure)
    ax = fig.axes[0]
    assert ax.get_xlim() == (0.0, 640.0)
    assert ax.get_ylim() == (480.0, 0.0)  # image rows grow downward
    assert ax.get_aspect() == 1.0
    border = [p for p in ax.patches if p.get_label() == "FOV border"]
    assert len(border) == 1 and (border[0].get_width(), border[0].get_height()) == (640, 480)
    track = ax.collections[-1].get_offsets()  # the centre track, drawn after the outlines
    rig = StereoRig()
    # at [0, -18, 0] m in {C} the target centre is in the left image fx b/2 / 18 px right of the centre
    np.testing.assert_allclose(track[0], [rig.cx + rig.fx * 0.2 / 18.0, rig.cy], atol=1e-6)
    outlines = [p for p in ax.patches if p.get_label() != "FOV border"]
    assert len(outlines) == 6
    for p in outlines:  # the target fills a good part of the image at 18 m, inside the FOV
        xy = p.get_xy()
        assert 0 < xy[:, 0].min() and xy[:, 0].max() < 640 and np.ptp(xy[:, 0]) > 100


def test_measurement_marks_split_reliable_and_unreliable(samples):
    from rpo.systems.reports.estimate import measurement_times

    good, bad = measurement_times(samples)
    np.testing.assert_allclose(bad, np.arange(15.0, T_END + 1, 15.0))
    expected = [k * CAPTURE for k in range(1, int(T_END / CAPTURE) + 1) if k % 3]
    np.testing.assert_allclose(good, expected)


def test_estimation_errors_are_estimate_minus_truth(samples):
    from rpo.systems.reports.estimate import estimation_errors

    e = estimation_errors(samples)
    np.testing.assert_allclose(e["pos_C"], np.tile(EST_OFFSET_C, (len(samples), 1)), atol=1e-12)
    np.testing.assert_allclose(e["att_deg"], 1.0, rtol=1e-9)


def test_fig8_has_errors_on_separate_axes_with_units(samples, tmp_path):
    from rpo.systems.reports.motion import fig8_figure, motion_errors, motion_report

    fig = fig8_figure(motion_errors(samples), samples)
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels == ["q_TC [-]", "attitude error [deg]", "position error [m]"]
    lines = {ln.get_label(): ln for ln in fig.axes[2].get_lines()}
    np.testing.assert_allclose(lines["|r_CT_C est - true|"].get_ydata(), np.linalg.norm(EST_OFFSET_C))  # not x10
    motion_report(read_system(SYSTEMS / "motion_estimation.ssd"), _result(samples), tmp_path)
    assert (tmp_path / "fig8_quaternion.png").stat().st_size > 0


def test_truth_loop_report_tracking_error_and_delta_v(samples, tmp_path):
    from rpo.systems.reports.registry import report_for

    structure = read_system(SYSTEMS / "truth_loop.ssd")
    report_for("truth_loop").write(structure, _result(samples), tmp_path)
    assert (tmp_path / "truth_loop.png").stat().st_size > 0
    text = (tmp_path / "summary.txt").read_text()
    data = json.loads((tmp_path / "summary.json").read_text())
    values = data.get("values", data)  # keyed form or the older label form
    dv = [v for k, v in values.items() if "delta" in k]
    m_C = float(structure.component("controller").params.get("m_C", 3.59))
    np.testing.assert_allclose(dv, [F_X * T_END / m_C], rtol=1e-9)  # constant force over the run
    track = [v for k, v in values.items() if "tracking" in k and "max" in k and isinstance(v, list)]
    np.testing.assert_allclose(track[0], [0.05, 0.0, 0.0], atol=2e-4)  # the 0.05 m X_T wobble, after 60 s
    assert "theta_LOS" in text


def test_animate_writes_a_gif_with_the_frames_asked(samples, tmp_path):
    from PIL import Image

    from rpo.systems.cli import main

    names = samples.dtype.names
    header = ",".join(f'"{n}"' for n in names)
    rows = "\n".join(",".join(repr(float(v)) for v in row) for row in samples[::10])
    (tmp_path / "results.csv").write_text(header + "\n" + rows + "\n")
    assert main(["animate", str(tmp_path), "--frames", "3", "--out", str(tmp_path / "a.gif")]) == 0
    with Image.open(tmp_path / "a.gif") as gif:
        assert gif.n_frames == 3
        assert gif.size[0] > gif.size[1] > 200  # two panels side by side


def test_animate_refuses_a_folder_without_results(tmp_path, capsys):
    from rpo.systems.cli import main

    assert main(["animate", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "results.csv not found" in err and len(err.splitlines()) == 1

"""Scenario C, following a nutating target (issue 14), on shortened runs.

The full 900 s run is ``rpo run nutating_follow`` (its report writes the
numbers and figures). Here: the committed files against their builders, the
truth-feedback loop over the synchronisation and 120 s of synchronised hold
(plain blocks, seconds), the refusal of an infeasible hold, and the vision
loop on a compressed time table (the system's blocks in this process, the
same master: slow, ~1 min).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rpo.blocks.controller import ControllerBlock
from rpo.blocks.errors import ParameterError
from rpo.blocks.frames import dcm
from rpo.systems.master.inprocess import simulate_blocks
from rpo.systems.master.options import RunOptions
from rpo.systems.nutating import BUILDERS, NUTATION, OMEGA0, nutating_follow
from rpo.systems.library import SYSTEMS
from rpo.systems.reports.nutating import image_observers, nutating_report, reference_in_H, series
from rpo.systems.reports.truth_loop import truth_loop_series
from rpo.systems.reports.common import block_params, vector
from rpo.systems.reports.twin import plain_system, truth_twin
from rpo.systems.ssp import read_system


@pytest.mark.usefixtures("project_fmus")
@pytest.mark.parametrize("name", sorted(BUILDERS))
def test_committed_ssd_matches_its_builder(name):
    built, committed = BUILDERS[name](), read_system(SYSTEMS / f"{name}.ssd")
    assert committed.stop_time == built.stop_time
    for a, b in zip(committed.components, built.components, strict=True):
        assert a.params == b.params, f"{name}.ssd is stale: run python -m rpo.systems.nutating"
    assert committed.connections == built.connections


@pytest.fixture(scope="module")
def truth(project_fmus):
    structure = nutating_follow()
    return structure, truth_twin(structure, stop_time=480.0)


def test_truth_feedback_holds_the_synchronised_point_within_5_cm(truth):
    structure, r = truth
    e = truth_loop_series(structure, r.samples)
    after = e["t"] >= 360.0  # blend into synchronisation ends at 300 s, + the loop's 60 s transient
    # issue 14 target 0.05 m per axis (measured 2.6 mm max over the full run, 0.15 deg theta_LOS)
    assert np.abs(e["err_T"][after]).max() <= 0.05
    assert e["theta_LOS_deg"][after].max() <= 1.0
    s = r.samples
    sync = s["controller.sync_fraction"]
    assert sync[s["time"] <= 200.0].max() == 0.0 and sync[s["time"] >= 300.0].min() == pytest.approx(1.0)
    assert s["controller.sync_feasible"].all()


def test_synchronised_hold_sweeps_the_space_cone_in_H(truth):
    structure, r = truth
    s = r.samples
    held = (s["time"] >= 360.0) & (s["time"] <= 480.0)
    # the hold point [0, 18, 0] m in {T} lies on the symmetry axis: it keeps the nutation angle,
    # 15 deg, from the angular momentum H (fixed in {I}, so turning in {H} at the orbit rate)
    I_T = np.array(NUTATION.inertia()).reshape(3, 3)
    q_TI, q_HI = vector(s, "dynamics.q_TI", 4)[held], vector(s, "dynamics.q_HI", 4)[held]
    h_H = np.array([dcm(qh) @ dcm(qt).T @ (I_T @ w) for qh, qt, w in
                    zip(q_HI, q_TI, vector(s, "dynamics.omega_IT_T")[held])])
    r_H = reference_in_H(s)[held]
    cos = np.einsum("ij,ij->i", r_H, h_H) / (np.linalg.norm(r_H, axis=1) * np.linalg.norm(h_H, axis=1))
    np.testing.assert_allclose(np.degrees(np.arccos(cos)), 15.0, atol=1e-6)
    # and sweeps the space cone: 120 s at 1.242 deg/s about H
    u = np.cross(h_H, r_H)
    turned = np.degrees(np.arccos(u[0] @ u[-1] / (np.linalg.norm(u[0]) * np.linalg.norm(u[-1]))))
    assert turned == pytest.approx(120.0 * math.degrees(NUTATION.space_cone_rate), abs=1.0)


def test_leaving_synchronisation_is_as_smooth_as_entering(project_fmus):
    structure = nutating_follow()
    ctl = structure.component("controller").params
    for i, v in enumerate([200.0, 300.0, 310.0, 370.0], start=1):  # in, hold 10 s, out again
        ctl[f"sync_t[{i}]"] = v
    r = truth_twin(structure, stop_time=400.0)  # the hold at 18 m lasts to 400 s
    e = truth_loop_series(structure, r.samples)
    s, t = r.samples["controller.sync_fraction"], e["t"]
    assert s[t >= 370.0].max() == 0.0  # back in {R}: the target turns under the chaser
    assert np.abs(e["err_T"][t >= 60.0]).max() <= 0.05  # the quintic keeps the way out smooth too
    rate = lambda lo, hi: (np.interp(hi, t, e["dv"]) - np.interp(lo, t, e["dv"])) / (hi - lo)  # noqa: E731
    # held inertially again the chaser stops thrusting against the centripetal demand
    # (measured 3.6 mm/s2 of thruster sum synchronised, 0.04 mm/s2 after; error 3.3 mm)
    assert rate(380.0, 400.0) < 0.1 * rate(280.0, 300.0)


def test_an_infeasible_hold_is_refused_before_the_run(project_fmus):
    ctl = block_params(ControllerBlock.spec, nutating_follow().component("controller").params)
    ctl["omega_IT_T_design"] = (8.0 * np.asarray(OMEGA0)).tolist()  # 8 deg/s spin: 64x the centripetal demand
    with pytest.raises(ParameterError, match=r"needs \d.* mm/s2 \(available 6.96 mm/s2\)"):
        ControllerBlock(ctl)
    ctl["sync_limit"] = 1  # fly as close as the limits allow: the largest feasible synchronisation
    assert 0.0 < ControllerBlock(ctl).sync.s_max < 1.0


# -- vision in the loop, compressed time table ------------------------------------------------
COMPRESSED = {"wp_t": [0.0, 20.0, 100.0, 150.0, 250.0, 330.0, 331.0, 332.0],
              "sync_t": [100.0, 150.0, 1e9, 1e9 + 1.0]}


@pytest.fixture(scope="module")
def vision(project_fmus):
    structure = nutating_follow(stop_time=330.0)
    ctl = structure.component("controller").params
    for name, values in COMPRESSED.items():
        for i, v in enumerate(values, start=1):
            ctl[f"{name}[{i}]"] = v
    grab = image_observers(structure)
    r = simulate_blocks(plain_system(structure), RunOptions(stop_time=330.0, observers=tuple(grab)))
    return structure, r, grab


@pytest.mark.slow
def test_vision_loop_follows_within_half_a_metre(vision):
    structure, r, _ = vision
    e = series(structure, r.samples)
    after = e["t"] >= 210.0  # synchronised at 150 s, + 60 s; includes the move in to 8 m
    assert np.abs(e["err_T"][after]).max() <= 0.5  # issue 14 target, per axis in {T}
    assert e["theta_LOS_deg"][after].max() <= 1.0
    assert e["rate_err_deg"][e["t"] >= 100.0].max() <= 0.05  # after convergence
    assert r.samples["estimator.est_valid"][e["t"] >= 20.0].min() > 0.5


@pytest.mark.slow
def test_report_compares_delta_v_with_truth_feedback(vision, tmp_path):
    structure, r, grab = vision
    summary = nutating_report(structure, r, tmp_path, grab[0].images)
    for name in ("nutating_path.png", "nutating_errors.png", "fig14_images.png", "summary.json"):
        assert (tmp_path / name).stat().st_size > 1000
    assert summary["delta_v"] > 0.1  # the synchronised hold costs ~3 mm/s2 of thrusting
    assert abs(summary["delta_v_vision_truth"] - 1.0) <= 0.2  # issue 14 target: within 20 %
    assert summary["sync_infeasible_samples"] == 0
    assert math.isfinite(summary["rate_estimation_error_after_convergence_max"])
    assert NUTATION.space_cone_rate > 0

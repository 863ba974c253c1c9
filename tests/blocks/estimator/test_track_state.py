"""Track state: loss after unreliable images or a blackout, re-acquisition, fast tumble.

The state machine alone (:class:`TrackMonitor`), then the estimator in the
plain scenario (``scenario_runs.py``) against the dynamics' ground truth.
"""

from __future__ import annotations

import numpy as np
import pytest
from scenario_runs import run_scenario

from rpo.blocks.estimator.track import ACQUIRING, LOST, TRACKING, TrackConfig, TrackMonitor
from rpo.systems.master.manipulators import Blackout


def test_monitor_acquires_first_then_tracks():
    m = TrackMonitor(TrackConfig())
    assert m.state == ACQUIRING and m.on_image(0.0) == "acquire"
    m.on_fused("acquire", False, "ambiguous")
    assert m.state == LOST and m.on_image(5.0) == "acquire"
    m.on_fused("acquire", True, "ok")
    assert m.state == TRACKING and m.on_image(10.0) == "rate"  # the rate guess is checked once
    m.on_fused("track", True, "ok")
    assert m.on_image(15.0) == "track"


def test_monitor_loses_the_track_after_n_unreliable_images():
    m = TrackMonitor(TrackConfig(max_unreliable=3))
    m.on_image(0.0)
    m.on_fused("acquire", True, "ok")
    for k in range(2):
        m.on_image(5.0 * (k + 1))
        m.on_fused("track", False, "icp residual")
        assert m.state == TRACKING
    m.on_fused("track", False, "icp residual")
    assert m.state == ACQUIRING and "3 consecutive unreliable" in m.reason
    assert m.on_image(20.0) == "acquire"


def test_monitor_loses_the_track_in_a_blackout():
    m = TrackMonitor(TrackConfig(blackout_s=20.0))
    m.on_image(0.0)
    m.on_fused("acquire", True, "ok")
    m.on_time(20.0)
    assert m.state == TRACKING  # 20 s without an image is still within the limit
    m.on_time(20.5)
    assert m.state == ACQUIRING and m.reason.startswith("blackout")


def test_monitor_without_acquisition_tracks_from_the_prior():
    m = TrackMonitor(TrackConfig(acquisition=False))
    assert m.on_image(0.0) == "track"
    m.on_fused("track", True, "ok (initialised)", initialised=True)
    assert m.state == TRACKING and m.on_image(5.0) == "track"  # no rate check without acquisition


@pytest.fixture(scope="module")
def blackout():
    # 3 deg/s per axis; the camera is dark for the steps starting in [20, 50) s
    return run_scenario(np.radians([3.0, -3.0, 3.0]), stop=80.0, manipulators=(Blackout("camera", 20.0, 50.0),))


def test_blackout_loses_the_track_and_reacquires(blackout):
    t, state, valid = blackout["t"], blackout["state"], blackout["valid"]
    # the last pair before the dark steps was captured at 15 s: lost 20 s later, valid never while lost
    lost = (t > 36.0) & (t < 50.0)
    assert np.all(state[lost] == ACQUIRING) and not np.any(valid[lost])
    assert np.all(state[(t > 20.0) & (t < 35.0)] == TRACKING)
    # the pairs from 50 s on are acquired again (measured: two ambiguous views, state LOST, then
    # re-acquired from the pair of 65 s), never valid until then
    assert not np.any(valid[(t > 36.0) & (state != TRACKING)])
    end = t >= 75.0
    assert np.all(state[end] == TRACKING) and np.all(valid[end])
    assert blackout["att_deg"][end].max() <= 2.0 and blackout["pos_m"][end].max() <= 0.2


def test_fast_tumble_is_tracked_after_the_rate_fix():
    # 10 deg/s per axis (issue 11 part 5): the first pair is acquired with the rate guess 0, the
    # second (87 deg later) fails the prediction and is acquired too, which fixes the rate
    run = run_scenario(np.radians([10.0, -10.0, 10.0]), stop=45.0, est={"r_CT_C0": [1.0, -17.5, 0.5]})
    after = run["t"] >= 25.0  # the rate fix is fused at 10 s; 2.1 deg at 20 s as the filter settles
    assert np.all(run["state"][after] == TRACKING) and np.all(run["valid"][after])
    assert run["att_deg"][after].max() <= 2.0, run["att_deg"][after].max()
    assert run["pos_m"][after].max() <= 0.2 and np.median(run["rate_deg_s"][after]) <= 0.5

"""The multi-rate master on real (pythonfmu) test FMUs with known answers.

The ramp FMU's output ``y`` is ``y0 + k * steps`` and ``x_out`` echoes the
``x_in`` it was given for its last step, so step counts, held values and the
order of evaluation can be read straight off the results.
"""

from __future__ import annotations

import numpy as np
import pytest
from fmpy.util import read_csv

from rpo.systems.errors import FmuStepError, SystemStructureError
from rpo.systems.master.manipulators import Blackout, Manipulator, RandomDrops
from rpo.systems.master.options import RunOptions
from rpo.systems.master.run import simulate_system
from rpo.systems.master.scheduler import gauss_seidel_order
from rpo.systems.structure import SystemStructure

pytestmark = pytest.mark.fmu


def two_rate(ramp_fmu, **kw) -> SystemStructure:
    s = SystemStructure("two_rate", base_step=0.1)
    s.add("fast", ramp_fmu, 0.1, k=1.0)
    s.add("slow", ramp_fmu, 0.5, k=10.0, **kw)
    s.connect("fast.y", "slow.x_in")
    s.connect("slow.y", "fast.x_in")
    return s


def col(result, name):
    return result.samples[name]


def test_step_counts_per_rate(ramp_fmu):
    r = simulate_system(two_rate(ramp_fmu), RunOptions(stop_time=2.0))
    assert r.steps == {"fast": 20, "slow": 4}
    # y = k * steps: the fast ramp reaches 20 at t = 2 s, the slow one 40
    np.testing.assert_allclose(col(r, "fast.y")[-1], 20.0)
    np.testing.assert_allclose(col(r, "slow.y")[-1], 40.0)


def test_slow_outputs_are_held_between_its_steps(ramp_fmu):
    r = simulate_system(two_rate(ramp_fmu), RunOptions(stop_time=2.0))
    t, slow = r.samples["time"], col(r, "slow.y")
    # the slow FMU's step [0.5 k, 0.5 (k+1)] is computed at tick 0.5 k and held until the next one
    for k in range(4):
        window = (t > 0.5 * k + 1e-9) & (t < 0.5 * (k + 1) - 1e-9)
        assert np.all(slow[window] == 10.0 * (k + 1))


def test_gauss_seidel_passes_fresh_values_along_the_order(ramp_fmu):
    r = simulate_system(two_rate(ramp_fmu), RunOptions(stop_time=1.0))
    t = r.samples["time"]
    # fast is declared first: slow's step at tick 0.5 s sees fast.y produced in that very tick (= 6)
    assert col(r, "slow.x_out")[np.isclose(t, 0.6)][0] == 6.0
    # the feedback edge slow -> fast carries slow's latest output: at 0.1 s fast has seen slow.y(0) = 0,
    # from 0.2 s on the 10 that slow produced at tick 0
    assert col(r, "fast.x_out")[np.isclose(t, 0.1)][0] == 0.0
    assert col(r, "fast.x_out")[np.isclose(t, 0.2)][0] == 10.0


def test_jacobi_delays_every_edge_by_one_step(ramp_fmu):
    r = simulate_system(two_rate(ramp_fmu), RunOptions(stop_time=1.0, algorithm="jacobi"))
    t = r.samples["time"]
    # at tick 0.5 s slow reads fast.y as it was at the start of the tick (= 5, not 6)
    assert col(r, "slow.x_out")[np.isclose(t, 0.6)][0] == 5.0


def test_order_follows_connections_then_declaration():
    assert gauss_seidel_order(["c", "a", "b"], {("a", "b"), ("b", "c")}) == ["a", "b", "c"]
    # a loop is cut at the first-declared component
    assert gauss_seidel_order(["cam", "est", "ctl", "dyn"],
                              {("dyn", "cam"), ("cam", "est"), ("est", "ctl"), ("ctl", "dyn"), ("dyn", "est")}) \
        == ["cam", "est", "ctl", "dyn"]


def test_vectors_strings_and_integers_cross(ramp_fmu):
    s = SystemStructure("vec", base_step=0.1)
    s.add("a", ramp_fmu, **{"v_in[1]": 1.5, "v_in[2]": -2.5, "label_in": "image-bytes"})
    s.add("b", ramp_fmu)
    s.connect("a.v_out", "b.v_in")
    s.connect("a.label_out", "b.label_in")
    r = simulate_system(s, RunOptions(stop_time=0.3))
    np.testing.assert_array_equal(col(r, "b.v_out[1]")[-1], 1.5)
    np.testing.assert_array_equal(col(r, "b.v_out[2]")[-1], -2.5)
    assert col(r, "b.n_steps")[-1] == 3


def test_results_stream_to_csv_readable_by_fmpy(ramp_fmu, tmp_path):
    r = simulate_system(two_rate(ramp_fmu), RunOptions(stop_time=1.0, out_dir=tmp_path, output_interval=0.2))
    data = read_csv(r.csv_path)
    np.testing.assert_allclose(data["time"], [0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
    np.testing.assert_allclose(data["fast.y"], data["time"] * 10, atol=1e-9)


def test_error_mid_run_names_component_time_status_and_keeps_results(ramp_fmu, tmp_path):
    s = two_rate(ramp_fmu, fail_at=1.0)
    with pytest.raises(FmuStepError) as info:
        simulate_system(s, RunOptions(stop_time=3.0, out_dir=tmp_path))
    err = info.value
    assert err.component == "slow" and err.t == pytest.approx(1.0) and err.status in ("discard", "error")
    assert "deliberate failure" in str(err) and "slow at t=1 s" in str(err)
    data = read_csv(tmp_path / "results.csv")
    assert data["time"][-1] == pytest.approx(1.0)  # everything before the failure is on disk
    assert len(data) == 11


def test_bad_parameter_fails_at_initialisation_with_its_name(ramp_fmu):
    s = two_rate(ramp_fmu, mass=-1.0)
    with pytest.raises(FmuStepError, match=r"mass must be > 0, got -1.0"):
        simulate_system(s, RunOptions(stop_time=1.0))


def test_structure_errors_are_gathered(ramp_fmu, tmp_path):
    s = SystemStructure("bad", base_step=0.1)
    s.add("a", ramp_fmu, 0.25)
    s.add("b", tmp_path / "missing.fmu")
    with pytest.raises(SystemStructureError) as info:
        s.validate()
    msg = str(info.value)
    assert "not a positive integer multiple of the base step" in msg and "missing.fmu" in msg


def test_unknown_variable_in_connection(ramp_fmu):
    s = two_rate(ramp_fmu)
    s.connections.append(type(s.connections[0])("fast", "nope", "slow", "x_in"))
    with pytest.raises(SystemStructureError, match=r"unknown variable fast.nope"):
        s.validate()


def test_manipulator_drops_a_publish(ramp_fmu):
    class DropSlowFirst(Manipulator):
        def keep_publish(self, component, t_start, t_end):
            return not (component == "slow" and t_end < 0.6)

    r = simulate_system(two_rate(ramp_fmu), RunOptions(stop_time=1.0, manipulators=(DropSlowFirst(),)))
    t = r.samples["time"]
    # fast never saw slow's first output (10): it kept the initial 0 until slow's second step published 20
    x = col(r, "fast.x_out")
    assert set(np.unique(x[t <= 0.6])) == {0.0} and x[-1] == 20.0


def test_blackout_and_random_drops(ramp_fmu):
    blackout, drops = Blackout("slow", 0.5, 1.5), RandomDrops("fast", 0.5, seed=3)
    r = simulate_system(two_rate(ramp_fmu), RunOptions(stop_time=2.0, manipulators=(blackout, drops)))
    assert blackout.dropped == [0.5, 1.0]  # slow's steps starting at 0.5 and 1.0 s
    assert 4 <= len(drops.dropped) <= 16   # ~half of fast's 20 steps (seeded)
    t, fast_x = r.samples["time"], col(r, "fast.x_out")
    # during the blackout fast keeps seeing slow's first output (10)
    assert np.all(fast_x[(t > 0.6) & (t < 1.55)] == 10.0)

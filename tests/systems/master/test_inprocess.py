"""Plain blocks in the master without FMI: the same answers as the FMUs."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from rpo.systems.errors import SystemStructureError
from rpo.systems.master.inprocess import BlockSlave, BlockSystem, simulate_blocks
from rpo.systems.master.observers import Observer, SlaveView
from rpo.systems.master.options import RunOptions
from rpo.systems.master.run import simulate_system
from rpo.systems.structure import SystemStructure

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures"


def _ramp_block_class():
    spec = importlib.util.spec_from_file_location("rpo_testramp_fmu", FIXTURES / "rpo_testramp_fmu.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.RampBlock


RampBlock = _ramp_block_class()


def blocks_two_rate(**slow_params) -> BlockSystem:
    s = BlockSystem("two_rate", base_step=0.1)
    s.add("fast", RampBlock({"k": 1.0}), 0.1)
    s.add("slow", RampBlock({"k": 10.0, **slow_params}), 0.5)
    s.connect("fast.y", "slow.x_in")
    s.connect("slow.y", "fast.x_in")
    return s


@pytest.mark.fmu
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_blocks_in_process_match_the_fmus(ramp_fmu, algorithm):
    fmus = SystemStructure("two_rate", base_step=0.1)
    fmus.add("fast", ramp_fmu, 0.1, k=1.0)
    fmus.add("slow", ramp_fmu, 0.5, k=10.0)
    fmus.connect("fast.y", "slow.x_in")
    fmus.connect("slow.y", "fast.x_in")
    options = RunOptions(stop_time=2.0, algorithm=algorithm)
    a, b = simulate_system(fmus, options), simulate_blocks(blocks_two_rate(), options)
    assert a.samples.dtype.names == b.samples.dtype.names
    for name in a.samples.dtype.names:
        np.testing.assert_array_equal(a.samples[name], b.samples[name], err_msg=name)
    assert a.steps == b.steps == {"fast": 20, "slow": 4}


def test_vectors_integers_and_strings_cross():
    s = BlockSystem("vec", base_step=0.1)
    s.add("a", RampBlock({"y0": 3.0}), **{"v_in[1]": 1.5, "v_in[2]": -2.5, "label_in": "image-bytes"})
    s.add("b", RampBlock())
    s.connect("a.v_out", "b.v_in")
    s.connect("a.label_out", "b.label_in")
    s.connect("a.y", "b.x_in")
    grabbed = {}

    class Grab(Observer):
        def on_step(self, component, t_end, view):
            if component == "b":
                grabbed[round(t_end, 6)] = view.get("label_out", "n_steps", "v_out[2]")

    r = simulate_blocks(s, RunOptions(stop_time=0.3, observers=(Grab(),)))
    np.testing.assert_array_equal(r.samples["b.v_out[1]"][-1], 1.5)
    assert r.samples["b.n_steps"][-1] == 3 and r.samples["b.x_out"][-1] == 6.0  # a.y of the same tick (a first): 3 + 3
    assert grabbed[0.3] == ["image-bytes", 3, -2.5]


def test_view_reads_by_name_only():
    slave = BlockSlave("r", RampBlock())
    view = SlaveView(slave)
    assert view["y"] == 0.0 and view.name == "r"
    assert not hasattr(view, "do_step") and not hasattr(view, "set_typed")
    with pytest.raises(KeyError, match="r: no variable 'nope'"):
        view.get("nope")


def test_block_errors_reach_the_caller_unchanged():
    s = blocks_two_rate(fail_at=1.0)
    with pytest.raises(Exception, match=r"deliberate failure at t=1.0") as info:
        simulate_blocks(s, RunOptions(stop_time=2.0))
    assert type(info.value).__name__ == "RpoError"  # the block's own exception, for pdb


def test_problems_are_gathered_before_running():
    s = BlockSystem("bad", base_step=0.1)
    s.add("a", RampBlock(), 0.25)
    s.add("b", RampBlock())
    s.connect("a.y", "b.x_in")
    s.connect("b.y", "b.x_in")
    s.connect("b.x_in", "a.x_in")
    s.add("c", RampBlock(), y=1.0)
    with pytest.raises(SystemStructureError) as info:
        simulate_blocks(s, RunOptions(stop_time=1.0))
    msg = str(info.value)
    assert "a: step 0.25 s is not a positive integer multiple" in msg
    assert "b.x_in is fed twice" in msg and "b.x_in is not an output" in msg
    assert "'y' is not an input (set to 1.0)" in msg
    with pytest.raises(SystemStructureError, match="a.nope: no such variable"):
        s.connect("a.nope", "b.x_in")


def _chain(stepping_order=()):
    s = BlockSystem("chain", base_step=0.1)
    s.add("a", RampBlock({"y0": 3.0}))
    s.add("b", RampBlock())
    s.connect("a.y", "b.x_in")
    s.stepping_order = list(stepping_order)
    return s


def test_stepping_order_decides_what_a_sampler_sees():
    # topological order (a first): b reads a.y of the same tick, 3 + 10 * 0.3;
    # an explicit order stepping b first hands it a.y of the previous tick, 3 + 10 * 0.2
    # (a camera stepped before the plant images the state at the start of its step)
    same_tick = simulate_blocks(_chain(), RunOptions(stop_time=0.3)).samples["b.x_out"][-1]
    previous = simulate_blocks(_chain(["b", "a"]), RunOptions(stop_time=0.3)).samples["b.x_out"][-1]
    assert same_tick == pytest.approx(6.0) and previous == pytest.approx(5.0)


def test_stepping_order_must_name_every_component():
    s = SystemStructure("chain", base_step=0.1)
    s.add("a", FIXTURES / "none.fmu")
    s.add("b", FIXTURES / "none.fmu")
    s.stepping_order = ["a"]
    with pytest.raises(SystemStructureError, match="stepping order"):
        s.validate()

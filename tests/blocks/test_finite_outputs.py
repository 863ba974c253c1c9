"""Blocks police their own state: a non-finite output stops the block that made it."""

import numpy as np
import pytest

from rpo.blocks.controller import ControllerBlock
from rpo.blocks.dynamics import DynamicsBlock
from rpo.blocks.errors import StateError
from rpo.blocks.ports import Block, BlockSpec, Port


class _Doubler(Block):
    """y = 2 x, x held; the initial output is x0 (a toy block for the check itself)."""

    spec = BlockSpec(name="doubler", doc="toy", inputs=(Port("x", "1", 2, "input"),),
                     outputs=(Port("y", "1", 2, "output"), Port("z", "1", 1, "output"),
                              Port("n", "1", 1, "an integer output", kind="integer")))

    def initialize(self, t0, u):
        return {"y": np.asarray(u["x"], float), "z": float(u["x"][0]), "n": 0}

    def step(self, t, dt, u):
        return {"y": 2.0 * np.asarray(u["x"], float), "z": float(u["x"][1]) * 1e308 * 10.0, "n": 1}


def test_finite_outputs_pass_unchanged():
    y = _Doubler().step(0.0, 0.1, {"x": np.array([1.0, -1e-300])})
    np.testing.assert_array_equal(y["y"], [2.0, -2e-300])


def test_a_nan_output_names_the_block_the_port_the_value_and_the_end_of_the_step():
    with pytest.raises(StateError) as err:
        _Doubler().step(4.9, 0.1, {"x": np.array([np.nan, 0.0])})
    assert str(err.value) == ("block doubler: output y not finite at t=5 s, the end of the step from t=4.9 s: "
                              "[nan, 0.0]")


def test_every_bad_port_is_named_and_overflow_counts():
    with pytest.raises(StateError, match=r"output y not finite .*\[inf, 2e\+300\] \(also not finite: z\)"):
        _Doubler().step(0.0, 1.0, {"x": np.array([1e308 * 10, 1e300])})


def test_initial_outputs_are_checked_too():
    with pytest.raises(StateError, match=r"output y not finite at t=0 s \(initial outputs\)"):
        _Doubler().initialize(0.0, {"x": np.array([0.0, np.inf])})


def test_the_dynamics_stops_where_its_state_blows_up():
    block = DynamicsBlock({"v_TC_H0": [1e300, 0.0, 0.0]})  # finite, but the first RK4 stage overflows
    block.initialize(0.0, {})
    with pytest.raises(StateError, match=r"^block dynamics: output \w+ not finite at t=0\.1 s, the end of the step "
                                         r"from t=0 s"):
        block.step(0.0, 0.1, {})


def test_blocks_that_take_bad_inputs_as_data_still_do():
    # the controller coasts on a NaN estimate (safe mode) and its outputs stay finite: no StateError
    y = ControllerBlock().step(0.0, 0.1, {"r_CT_C": np.array([np.nan, -18.0, 0.0])})
    assert y["safe_mode"] is True
    assert np.all(np.isfinite(y["F_C"]))

"""The controller's one-call step (``kernels.step_law``) against its Python path, bit for bit.

A block without synchronisation or quantised thrusters runs the whole step in
``step_law``; the others run ``_control_python`` (Python calls around
``control_law``). Both must give the same bits on the same inputs, through
safe mode, a lost gyro and re-acquisition, and the outputs must be views of
the one array the output check and the FMU read.
"""

import numpy as np
import pytest

from rpo.blocks.controller import ControllerBlock
from rpo.blocks.controller.allocation import _clip
from rpo.blocks.controller.block import kernels
from rpo.blocks.controller.spec import SPEC

K = kernels()


def _bits(value):
    return np.asarray(value, dtype=float).view(np.uint64)


def test_clip_same_bits_as_numpy_clip():
    rng = np.random.default_rng(1)
    edge = [0.0, -0.0, 0.05, -0.05, 0.07, -0.07, 1e-300, -1e-300, np.inf, -np.inf, np.nan]
    x = np.concatenate((edge, rng.normal(0.0, 0.05, 2000)))
    for lo, hi in ((0.0, 0.05), (-0.0, 0.05), (-0.005, 0.005), (0.0, -0.0)):
        want = _clip(x, lo, hi)
        got = np.array([K.clip(v, lo, hi) for v in x])
        np.testing.assert_array_equal(_bits(got), _bits(want))


def _inputs(rng, n):
    """A sequence like the main job's: tracking, dropouts, a lost gyro, bad and degenerate estimates."""
    steps = []
    for i in range(n):
        u = {"r_CT_C": np.array([0.0, -18.0, 0.0]) + rng.normal(0, 1.0, 3), "v_TC_C": rng.normal(0, 0.05, 3),
             "q_TC": np.array([0.0, 0.0, 0.0, 1.0]) + rng.normal(0, 0.1, 4),
             "omega_IT_T": rng.normal(0, 0.01, 3), "est_valid": bool(rng.random() > 0.1),
             "omega_IC_C": rng.normal(0, 0.02, 3)}
        kind = i % 17
        if kind == 3:
            u["omega_IC_C"][1] = np.nan  # lost gyro: zero torque, S_a held
        elif kind == 5:
            u["r_CT_C"][2] = np.inf  # broken estimate: coast
        elif kind == 7:
            u["q_TC"][:] = 0.0  # degenerate quaternion: coast
        elif kind == 11:
            u["v_TC_C"] *= 1e3  # saturated thrust
        steps.append((0.1 * i, 0.1, u))
    return steps


@pytest.mark.parametrize("params", [
    {},
    {"pos_law": 3, "att_law": 0, "los_point_T": [0.2, -0.1, 0.3]},
    {"pos_law": 0, "wp_n": 2, "wp_t": [0, 5, 6, 7, 8, 9, 10, 11], "T_max": [1e-4, 2e-3, 5e-3]},
    {"wp_n": 4, "wp_t": [10, 20, 30, 45, 50, 51, 52, 53], "wp_r_T": [0, 18, 0, 0, 18, 5, 3, 18, 5] + [0] * 15},
    {"wp_n": 1},
])
def test_one_call_step_same_bits_as_the_python_path(params):
    fast, slow = ControllerBlock(params), ControllerBlock(params)
    assert fast._fixed_ref
    slow._fixed_ref = False  # the Python path the blocks that synchronise or quantise take
    steps = _inputs(np.random.default_rng(len(params)), 600)
    pairs = [(fast.initialize(0.0, steps[0][2]), slow.initialize(0.0, steps[0][2]))]
    pairs += [(fast.step(t, dt, u), slow.step(t, dt, u)) for t, dt, u in steps]
    assert any(a["safe_mode"] for a, _ in pairs) and not all(a["safe_mode"] for a, _ in pairs)
    for i, (a, b) in enumerate(pairs):
        assert a.keys() == b.keys()
        for name in a:
            assert type(a[name]) is type(b[name]), (i, name)
            np.testing.assert_array_equal(_bits(a[name]), _bits(b[name]), err_msg=f"step {i}: {name}")


@pytest.mark.parametrize("params", [{}, {"thr_min_impulse": 5e-5}, {"sync_on": True}])
def test_outputs_are_views_of_the_one_flat_array(params):
    block = ControllerBlock(params)
    u = _inputs(np.random.default_rng(2), 1)[0][2]
    y = block.step(0.0, 0.1, u)
    real = [p for p in SPEC.outputs if p.kind == "real"]
    assert y.flat.size == sum(p.size for p in real) == K.N_REAL
    np.testing.assert_array_equal(y.flat, np.concatenate([np.atleast_1d(y[p.name]) for p in real]))
    for p in real:
        if p.size > 1:
            assert np.shares_memory(y[p.name], y.flat), p.name
    assert {type(y[p.name]) for p in real if p.size == 1} == {float}


def test_inputs_as_lists_or_arrays_give_the_same_bits():
    from rpo.blocks.controller import block as module

    assert set(module._VECTORS) == {p.name for p in SPEC.inputs if p.kind == "real"}
    as_arrays, as_lists = ControllerBlock(), ControllerBlock()
    for t, dt, u in _inputs(np.random.default_rng(4), 40):
        listed = {k: v.tolist() if isinstance(v, np.ndarray) else v for k, v in u.items()}
        assert as_arrays.accept_inputs(u)["r_CT_C"] is u["r_CT_C"]  # the fast path: no copy
        a, b = as_arrays.step(t, dt, u), as_lists.step(t, dt, listed)
        for name in a:
            np.testing.assert_array_equal(_bits(a[name]), _bits(b[name]), err_msg=name)
    partial = as_arrays.accept_inputs({"r_CT_C": np.zeros(3)})  # missing ports: their defaults
    assert partial["est_valid"] is True and partial["q_TC"].tolist() == [0.0, 0.0, 0.0, 1.0]

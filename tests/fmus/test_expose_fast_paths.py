"""BlockFmu's per-step fast paths give what the per-port getters give.

get_real answers each list of value references from a plan made once (the
whole list in order, one element, any subset in any order); a block that
returns :class:`~rpo.blocks.ports.FlatOutputs` is read with one ``tolist``.
"""

import numpy as np
import pytest

from rpo.blocks.dynamics import SPEC as DYNAMICS
from rpo.blocks.ports import FlatOutputs


def _started(cls, name):
    fmu = cls(instance_name=name, resources=".")
    fmu.setup_experiment(0.0, None, None)
    fmu.enter_initialization_mode()
    fmu.exit_initialization_mode()
    return fmu


def _by_getter(fmu, vrs):
    # the per-element getters registered for every output: the reference
    return [float(fmu.vars[vr].getter()) for vr in vrs]


@pytest.fixture()
def dynamics():
    from rpo.fmus.rpo_dynamics_fmu import RpoDynamics

    fmu = _started(RpoDynamics, "dyn")
    fmu.set_real([fmu._by_name("F_C[1]").value_reference], [0.02])
    assert fmu.do_step(0.0, 0.1) is True
    return fmu


def test_every_list_shape_reads_the_same_values_as_the_getters(dynamics):
    outs = list(dynamics._out_vrs)
    rng = np.random.default_rng(3)
    shuffled = [outs[i] for i in rng.permutation(len(outs))[:17]]
    for vrs in (outs, outs[5:6], shuffled, shuffled + shuffled[:3], []):
        assert dynamics.get_real(list(vrs)) == _by_getter(dynamics, vrs)
        assert dynamics.get_real(list(vrs)) == _by_getter(dynamics, vrs)  # the second time from the plan


def test_the_flat_read_follows_the_step(dynamics):
    vr = dynamics._by_name("r_TC_H[1]").value_reference
    before = dynamics.get_real([vr])
    assert dynamics.do_step(0.1, 0.1) is True
    assert dynamics.get_real([vr]) == _by_getter(dynamics, [vr]) != before


def test_an_answer_is_a_fresh_list(dynamics):
    outs = list(dynamics._out_vrs)
    first = dynamics.get_real(outs)
    first[0] = -1.0
    assert dynamics.get_real(outs)[0] != -1.0


def test_inputs_and_parameters_still_go_through_their_getters(dynamics):
    vr_in = dynamics._by_name("F_C[1]").value_reference
    vr_par = dynamics._by_name("m_C").value_reference
    out = dynamics._out_vrs[0]
    assert dynamics.get_real([vr_in, vr_par, out]) == [0.02, DYNAMICS.port("m_C").default, _by_getter(dynamics, [out])[0]]


def test_set_real_plans_store_by_name_and_refuse_outputs(dynamics):
    vrs = [dynamics._by_name(n).value_reference for n in ("T_C[3]", "F_C[2]")]
    dynamics.set_real(vrs, [1e-4, -0.01])
    dynamics.set_real(vrs, [2e-4, -0.02])
    assert dynamics.value("T_C[3]") == 2e-4 and dynamics.value("F_C[2]") == -0.02
    dynamics.set_real([dynamics._out_vrs[0]], [1.0])  # an output: pythonfmu's TypeError, logged by the guard
    assert dynamics._rpo_failure is not None and "fmi2SetReal" in dynamics._rpo_failure


def test_the_dynamics_outputs_are_views_of_one_flat_array_in_spec_order(dynamics):
    y = dynamics._out
    assert type(y) is FlatOutputs and y.flat.size == len(dynamics._out_vrs)
    np.testing.assert_array_equal(y.flat, np.concatenate([np.atleast_1d(y[p.name]) for p in DYNAMICS.outputs]))
    assert all(np.shares_memory(y[p.name], y.flat) for p in DYNAMICS.outputs)


def test_a_plain_mapping_and_flat_outputs_flatten_alike(dynamics):
    y = dynamics._out
    flat = dynamics._flatten()
    dynamics._out, dynamics._flat = {k: np.array(v) for k, v in y.items()}, None
    assert dynamics._flatten() == flat


def test_inputs_reach_the_block_as_set_each_port_its_own_values(dynamics):
    dynamics.set_real([dynamics._by_name(n).value_reference for n in ("F_C[3]", "T_C[1]")], [0.03, -1e-4])
    u = dynamics._checked_inputs()
    np.testing.assert_array_equal(u["F_C"], [0.02, 0.0, 0.03])
    np.testing.assert_array_equal(u["T_C"], [-1e-4, 0.0, 0.0])
    u["F_C"][:] = 5.0  # a block writing into one input does not touch another
    np.testing.assert_array_equal(u["T_C"], [-1e-4, 0.0, 0.0])


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_a_bad_input_element_is_refused_naming_its_port(dynamics, bad):
    dynamics.set_real([dynamics._by_name("T_C[2]").value_reference], [bad])
    assert dynamics.do_step(0.1, 0.1) is False
    assert any("T_C: not finite" in m.msg for m in dynamics.log_queue)
    assert not any("F_C" in m.msg for m in dynamics.log_queue)


def test_a_block_that_accepts_bad_inputs_gets_them_as_they_are():
    from rpo.fmus.rpo_controller_fmu import RpoController

    fmu = _started(RpoController, "ctl")
    fmu.set_real([fmu._by_name("r_CT_C[2]").value_reference], [float("nan")])
    u = fmu._checked_inputs()
    assert np.isnan(u["r_CT_C"][1]) and u["r_CT_C"][0] == 0.0 and u["r_CT_C"][2] == 0.0
    assert u["est_valid"] is True and u["q_TC"].tolist() == [0.0, 0.0, 0.0, 1.0]
    assert fmu.do_step(0.0, 0.1) is True  # the controller flags it and coasts (safe mode)

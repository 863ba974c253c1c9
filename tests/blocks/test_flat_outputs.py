"""FlatOutputs: the output check reads the one array, and a changed mapping is checked port by port."""

import math

import numpy as np
import pytest

from rpo.blocks.errors import StateError
from rpo.blocks.ports import BlockSpec, FlatOutputs, Port, check_outputs

SPEC = BlockSpec("two", "test block", outputs=(Port("a", "m", 3, "a vector"), Port("b", "1", 1, "a scalar"),
                                               Port("ok", "1", 1, "a flag", kind="boolean")))


def _outputs(values):
    flat = np.array(values, dtype=float)
    y = FlatOutputs({"a": flat[0:3], "b": flat[3:4], "ok": True})
    y.flat = flat
    return y


def test_a_finite_flat_array_passes():
    check_outputs(SPEC, _outputs([1.0, 2.0, 3.0, 4.0]), 1.0, 0.9)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_bad_element_is_named_with_its_port(bad):
    with pytest.raises(StateError, match=r"output b not finite at t=1 s"):
        check_outputs(SPEC, _outputs([1.0, 2.0, 3.0, bad]), 1.0, 0.9)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_large_finite_values_whose_sum_overflows_pass():
    check_outputs(SPEC, _outputs([1e308, 1e308, 1e308, 1e308]), 1.0, 0.9)


@pytest.mark.parametrize("change", ["setitem", "update"])
def test_a_value_replaced_after_creation_drops_flat_and_is_checked(change):
    y = _outputs([1.0, 2.0, 3.0, 4.0])
    if change == "setitem":
        y["a"] = np.array([1.0, math.nan, 3.0])
    else:
        y.update(a=np.array([1.0, math.nan, 3.0]))
    assert y.flat is None
    with pytest.raises(StateError, match=r"output a not finite"):
        check_outputs(SPEC, y, 1.0, 0.9)


def test_without_flat_the_mapping_is_checked_port_by_port():
    y = FlatOutputs({"a": np.array([1.0, 2.0, math.nan]), "b": 1.0, "ok": True})
    with pytest.raises(StateError, match=r"output a not finite"):
        check_outputs(SPEC, y, 1.0, 0.9)

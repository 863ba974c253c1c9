"""The unit table against SI decompositions, and an unknown unit failing the build."""

from __future__ import annotations

import math
import re
import textwrap

import pytest

from rpo.fmus.units import BASE_UNITS, UNITS, UnitError, si_unit, unit_definitions

# the SI decompositions written out once, independently of rpo.fmus.units:
# N = kg m s^-2; torque N m = kg m^2 s^-2; angular momentum N m s = kg m^2 s^-1
ATOMS = {
    "1": {}, "DN": {}, "px": {},
    "kg": {"kg": 1}, "m": {"m": 1}, "s": {"s": 1}, "rad": {"rad": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
}


def decompose(unit: str) -> tuple[dict[str, int], float]:
    """``"N m/s2"`` -> exponents over the base units, and the factor (deg only)."""
    if unit == "deg":
        return {"rad": 1}, math.pi / 180.0
    out: dict[str, int] = {}
    numerator, _, denominator = unit.partition("/")
    for sign, part in ((1, numerator), (-1, denominator)):
        for token in part.split():
            atom, power = re.fullmatch(r"([A-Za-z1]+?)(\d*)", token).groups()
            for base, exp in ATOMS[atom].items():
                out[base] = out.get(base, 0) + sign * exp * int(power or 1)
    return {b: e for b, e in out.items() if e}, 1.0


@pytest.mark.parametrize("name", [n for n, u in UNITS.items() if u is not None])
def test_table_entry_matches_its_si_decomposition(name):
    exponents, factor = decompose(name)
    assert dict(UNITS[name].exponents) == exponents
    assert UNITS[name].factor == pytest.approx(factor, rel=1e-15)


def test_a_few_decompositions_spelled_out():
    assert dict(UNITS["N"].exponents) == {"kg": 1, "m": 1, "s": -2}
    assert dict(UNITS["N m s"].exponents) == {"kg": 1, "m": 2, "s": -1}
    assert dict(UNITS["rad2/s3"].exponents) == {"rad": 2, "s": -3}
    assert UNITS["deg"].factor == pytest.approx(0.017453292519943295)


def test_every_declared_unit_is_in_the_table():
    from rpo.blocks.controller import SPEC as CONTROLLER
    from rpo.blocks.dynamics import SPEC as DYNAMICS
    from rpo.blocks.estimator.spec import SPEC as ESTIMATOR
    from rpo.renderer.block import SPEC as CAMERA

    declared = {p.unit for spec in (CONTROLLER, DYNAMICS, ESTIMATOR, CAMERA)
                for p in (*spec.inputs, *spec.outputs, *spec.params)}
    assert declared <= set(UNITS), sorted(declared - set(UNITS))
    assert "mixed" in declared and UNITS["mixed"] is None  # the covariance diagonal: no unit attribute


def test_unknown_unit_is_one_line_naming_it():
    with pytest.raises(UnitError, match=r"^cam\.t_exp: unknown unit 'ms' \(add it to rpo\.fmus\.units\.UNITS"):
        si_unit("ms", "cam.t_exp")
    with pytest.raises(ValueError):  # UnitError is a ValueError too
        si_unit("furlong")


def test_unit_definitions_element():
    root = unit_definitions(["N", "deg", "1", "N"])
    assert [u.get("name") for u in root] == ["1", "N", "deg"]
    base = {u.get("name"): u.find("BaseUnit").attrib for u in root}
    assert base["1"] == {}  # dimensionless, stated
    assert base["N"] == {"kg": "1", "m": "1", "s": "-2"}
    assert float(base["deg"]["factor"]) == pytest.approx(math.pi / 180) and base["deg"]["rad"] == "1"
    assert set(BASE_UNITS) >= {k for b in base.values() for k in b if k != "factor"}


@pytest.mark.fmu
def test_unknown_unit_fails_the_build(tmp_path):
    from rpo.fmus.build import build_fmu

    script = tmp_path / "rpo_badunit_fmu.py"
    script.write_text(textwrap.dedent('''
        from rpo.blocks.ports import Block, BlockSpec, Port
        from rpo.fmus._expose import BlockFmu


        class BadUnitBlock(Block):
            spec = BlockSpec(name="badunit", doc="A block with a unit typo.",
                             outputs=(Port("t_exp", "ms", 1, "exposure"),))

            def initialize(self, t0, u):
                return {"t_exp": 0.0}


        class RpoBadUnit(BlockFmu):
            block_class = BadUnitBlock
    '''))
    with pytest.raises(UnitError, match=r"badunit\.t_exp: unknown unit 'ms'"):
        build_fmu(script, tmp_path / "out")
    assert not list((tmp_path / "out").glob("*.fmu"))

"""Earth constants and mean motion against published values; each constant defined once."""

import math
import re
from pathlib import Path

import pytest

from rpo.blocks.constants import J2, MU, R_E, mean_motion
from rpo.blocks.errors import ParameterError

ROOT = Path(__file__).resolve().parents[2]


def test_values_are_wgs84_egm96():
    assert (MU, R_E, J2) == (3.986004418e14, 6378137.0, 1.08262668e-3)


def test_geostationary_radius_turns_at_earth_rate():
    # a GEO orbit (a = 42 164.17 km) turns with the Earth: 7.292115e-5 rad/s, one sidereal day 86 164.09 s
    # (IERS Conventions 2010; Vallado table 2-1). Rounding of a to 10 m: 4e-7 relative.
    assert mean_motion(42164.17e3) == pytest.approx(7.292115e-5, rel=1e-6)
    assert 2 * math.pi / mean_motion(42164.17e3) == pytest.approx(86164.09, rel=1e-6)


def test_iss_like_orbit_period():
    # circular orbit at 420 km: period 92.97 min (T = 2 pi sqrt(a^3 / mu), written out here)
    a = R_E + 420e3
    assert mean_motion(a) == pytest.approx(math.sqrt(MU / (a * a * a)), rel=1e-15)
    assert 2 * math.pi / mean_motion(a) / 60 == pytest.approx(92.97, abs=0.01)


@pytest.mark.parametrize("a", [0.0, -R_E, math.nan, math.inf])
def test_bad_semi_major_axis_raises(a):
    with pytest.raises(ParameterError, match="semi-major axis"):
        mean_motion(a)


def test_each_constant_defined_once_in_the_code():
    # a second copy of a constant is a second place to forget: only blocks/constants.py holds the literals
    pattern = re.compile(r"3\.986004418e14|6378137(\.0)?\b|1\.08262668e-3")
    found = [str(p.relative_to(ROOT)) for d in ("blocks", "renderer", "fmus", "systems", "bench")
             for p in sorted((ROOT / d).rglob("*.py"))
             for line in p.read_text().splitlines() if pattern.search(line)]
    assert found == ["blocks/constants.py"] * 3

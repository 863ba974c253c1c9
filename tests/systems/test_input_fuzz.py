"""Property-based fuzz of what comes from outside: .ssd files and run options.

Whatever the input, ``rpo`` ends with exit 0 or 2, never a traceback, and an
error is at most three lines of stderr with one ``rpo: error:`` line. The CLI
runs in-process (``rpo.systems.cli.main``); examples are derandomized with a
fixed count so CI is deterministic and the file stays under ~20 s.
"""

from __future__ import annotations

import contextlib
import io
import math
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rpo.errors import RpoError
from rpo.systems.api import load_system
from rpo.systems.cli import main
from rpo.systems.ssp import write_ssd
from rpo.systems.structure import SystemStructure

pytestmark = pytest.mark.fmu

FUZZ = settings(max_examples=40, derandomize=True, deadline=None, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


def cli(*args) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            rc = main([str(a) for a in args])
        except SystemExit as exc:  # argparse refuses a value that is not a number
            rc = exc.code
    return rc, err.getvalue()


def assert_clean(rc: int, err: str) -> None:
    assert rc in (0, 2), err
    assert "Traceback" not in err
    if rc == 2:
        lines = [line for line in err.splitlines() if line.strip()]
        assert len(lines) <= 3, err
        assert sum(line.startswith("rpo: error:") for line in lines) == 1, err


@pytest.fixture(scope="module")
def ramp_ssd(ramp_fmu, tmp_path_factory) -> Path:
    s = SystemStructure("ramps", base_step=0.1, stop_time=1.0)
    s.add("a", ramp_fmu, 0.1, k=2.0)
    s.add("b", ramp_fmu, 0.2)
    s.connect("a.y", "b.x_in")
    s.connect("a.v_out", "b.v_in")
    return write_ssd(s, tmp_path_factory.mktemp("fuzz") / "ramps.ssd")


# numbers as a user types them, and junk; a finite stop time over 3 s is left out (a long run)
NUMBER_TEXT = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["", " ", "inf", "-inf", "nan", "1e400", "-0", "0x10", "1_0", "1,2", "abc", "0.1", "0.5"]),
    st.text(alphabet="0123456789.-+eEinfa ,", max_size=8),
)


def _not_long(text: str) -> bool:
    try:
        value = float(text)
    except ValueError:
        return True
    return not (math.isfinite(value) and value > 3.0)


@FUZZ
@given(stop=NUMBER_TEXT.filter(_not_long), interval=st.one_of(st.none(), NUMBER_TEXT))
def test_fuzz_stop_time_and_output_interval(ramp_ssd, stop, interval):
    extra = [] if interval is None else ["--output-interval=" + interval]
    with tempfile.TemporaryDirectory() as out:
        assert_clean(*cli("run", ramp_ssd, "--no-progress", "--out", out, "--stop-time=" + stop, *extra))


@FUZZ
@given(target=st.sampled_from(["a.k", "a.y0", "a.mass", "a.v_in", "a.label_in", "a.nope", "b.x_in", "zz.k",
                               "a.", ".k", "a.v_in[3]"]),
       value=st.one_of(NUMBER_TEXT, st.text(max_size=12)))
def test_fuzz_set(ramp_ssd, target, value):
    with tempfile.TemporaryDirectory() as out:
        assert_clean(*cli("run", ramp_ssd, "--no-progress", "--out", out, "--stop-time", "0.4",
                          "--set", f"{target}={value}"))


# -- the .ssd reader: mutated values and mutated XML ---------------------------------------------
_VALUE_ATTRS = ('value="', 'baseStepSize="', 'stopTime="', 'startTime="', 'name="', 'source="',
                'startElement="', 'endConnector="')


@st.composite
def mutated_ssd(draw, text: str) -> str:
    kind = draw(st.sampled_from(["value", "cut", "insert", "delete"]))
    if kind == "value":  # one attribute value replaced by junk or a number as typed
        attr = draw(st.sampled_from([a for a in _VALUE_ATTRS if a in text]))
        starts = [i for i in range(len(text)) if text.startswith(attr, i)]
        i = draw(st.sampled_from(starts)) + len(attr)
        j = text.index('"', i)
        new = draw(st.one_of(NUMBER_TEXT, st.text(alphabet=st.characters(exclude_characters='"&<'), max_size=10)))
        return text[:i] + new + text[j:]
    i = draw(st.integers(0, len(text)))
    if kind == "cut":
        return text[:i]
    if kind == "insert":
        return text[:i] + draw(st.text(max_size=6)) + text[i:]
    j = draw(st.integers(i, min(len(text), i + 40)))
    return text[:i] + text[j:]


@settings(FUZZ, max_examples=100)  # no FMU runs here: cheap
@given(data=st.data())
def test_fuzz_ssd_reader(ramp_ssd, data):
    text = data.draw(mutated_ssd(ramp_ssd.read_text()))
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzzed.ssd"
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
        assert_clean(*cli("info", path))
        try:  # read and validate, as a run does before it loads anything (no stepping: a fuzzed
            load_system(path, build=False).validate()  # base step could make a run arbitrarily long)
        except RpoError as exc:
            assert "\n" not in str(exc)

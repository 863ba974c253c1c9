"""Recording fast paths: reused CSV text, reused slave reads, prepared FMI buffers."""

from __future__ import annotations

import os
from types import SimpleNamespace

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from rpo.systems.errors import FmuStepError, OutputError
from rpo.systems.master.csv_helper import HelperWriter, literal
from rpo.systems.master.observers import CsvWriter, read_results
from rpo.systems.outputs import LineWriter
from rpo.systems.master.run import _Recording
from rpo.systems.master.slaves import open_slaves
from rpo.systems.structure import SystemStructure


def test_reused_text_is_exactly_repr_per_value(tmp_path):
    # the oracle: repr of every value, row by row; the writer reuses the text of a value
    # equal to the one above it, which must not merge 0.0 with -0.0 nor lose a NaN
    zero = 0.0
    same = 1.0 / 3.0
    rows = [[zero, same, 2.0, float("nan")], [-0.0, same, 2.0, float("nan")], [zero, 1.0 / 3.0, -0.0, 5e-324],
            [0.0, np.nextafter(1.0 / 3.0, 1.0), 2.0, float("inf")]]
    csv = CsvWriter(tmp_path / "results.csv")
    csv.on_start(["a", "b", "c", "d"], 0.0, 0.3)
    for n, row in enumerate(rows):
        csv.on_sample(0.1 * n, list(row))
    csv.on_finish(True)
    lines = csv.path.read_text().splitlines()[1:]
    assert lines == [",".join(repr(float(v)) for v in [0.1 * n, *row]) for n, row in enumerate(rows)]
    back = read_results(csv.path, csv.stamp)
    assert np.signbit(back["a"][1]) and not np.signbit(back["a"][2]) and np.signbit(back["c"][2])


def test_a_row_with_integers_is_written_as_before(tmp_path):
    csv = CsvWriter(tmp_path / "results.csv")
    csv.on_start(["n", "flag"], 0.0, 0.1)
    csv.on_sample(0.0, [3, True])
    csv.on_sample(0.1, [3.0, False])
    csv.on_finish(True)
    assert csv.path.read_text().splitlines()[1:] == ["0.0,3.0,1", "0.1,3.0,0"]


@pytest.mark.parametrize("helper", [True, False])
def test_the_writers_copy_is_the_file_read_back_to_the_bit(tmp_path, helper):
    # signed zeros, a subnormal, infinities, integers and booleans: what the file holds as text
    rows = [[0.0, -0.0, 5e-324, 3], [float("inf"), -float("inf"), 1.0 / 3.0, True],
            [np.nextafter(1.0, 2.0), -1e300, float("nan"), False]]
    csv = CsvWriter(tmp_path / "results.csv", helper=helper)
    csv.on_start(["a", "b", "c", "n"], 0.0, 0.2)
    for n, row in enumerate(rows):
        csv.on_sample(0.1 * n, list(row))
    csv.on_finish(True)
    mine, back = csv.mirrored(), read_results(csv.path, csv.stamp)
    assert mine.dtype == back.dtype and mine.shape == back.shape == (3,)
    for name in back.dtype.names:
        a, b = mine[name], back[name]
        assert np.array_equal(np.isnan(a), np.isnan(b)), name
        assert np.array_equal(a[~np.isnan(a)].view(np.uint64), b[~np.isnan(b)].view(np.uint64)), name
    assert csv.mirrored() is None  # handed over once


def test_a_failed_run_hands_no_copy_over(tmp_path, monkeypatch):
    csv = CsvWriter(tmp_path / "results.csv")
    csv.on_start(["a"], 0.0, 0.1)
    csv.on_sample(0.0, [1.0])
    csv.on_finish(False)
    assert csv.mirrored() is None  # the caller reads what is on disk
    # a run that ended well but whose last rows could not be written: no copy either
    csv = CsvWriter(tmp_path / "results2.csv")
    csv.on_start(["a"], 0.0, 0.1)
    csv.on_sample(0.0, [1.0])

    real_close = csv._helper.close

    def full_disk(ok):
        real_close(ok)  # the helper process ends as it would
        raise OutputError("no space left on device")

    monkeypatch.setattr(csv._helper, "close", full_disk)
    with pytest.raises(OutputError):
        csv.on_finish(True)
    assert csv.mirrored() is None


class _Counting:
    """A slave whose outputs are ``[k, 10 k]`` after k changes; counts its reads."""

    def __init__(self, name: str, counts_changes: bool = True) -> None:
        self.name, self.reads, self.k = name, 0, 0
        self.variables = {"y": SimpleNamespace(type="Real"), "z": SimpleNamespace(type="Integer")}
        if counts_changes:
            self.changes = 0

    def step(self) -> None:
        self.k += 1
        if hasattr(self, "changes"):
            self.changes += 1

    def vr(self, name):
        return {"y": 0, "z": 1}[name]

    def type_of(self, name):
        return "Real" if name == "y" else "Integer"

    def get_typed(self, kind, vrs):
        self.reads += 1
        return [float(self.k)] if kind == "Real" else [10 * self.k]


def test_a_slave_that_has_not_changed_is_not_read_again():
    slow, fast, plain = _Counting("slow"), _Counting("fast"), _Counting("plain", counts_changes=False)
    rec = _Recording({"slow": slow, "fast": fast, "plain": plain},
                     ["slow.y", "slow.z", "fast.y", "plain.y"])
    assert rec.read() == [0.0, 0.0, 0.0, 0.0]
    fast.step()
    plain.step()
    row = rec.read()
    assert row == [0.0, 0.0, 1.0, 1.0] and all(type(v) is float for v in row)  # Integer columns as floats too
    assert (slow.reads, fast.reads, plain.reads) == (2, 2, 2)  # slow: Real and Integer, once each
    slow.step()
    assert rec.read() == [1.0, 10.0, 1.0, 1.0]
    assert (slow.reads, fast.reads, plain.reads) == (4, 2, 3)  # a slave without a change count: every row


@pytest.mark.fmu
def test_prepared_buffers_read_and_write_what_fmpy_does(ramp_fmu):
    s = SystemStructure("values", base_step=0.1)
    s.add("ramp", ramp_fmu, 0.1, k=2.0)
    with open_slaves(s.components) as slaves:
        slave = slaves["ramp"]
        slave.setup(0.0)
        slave.enter_initialization()
        slave.exit_initialization()
        reals = [v.valueReference for v in slave.variables.values() if v.type == "Real"]
        inputs = [v.valueReference for v in slave.variables.values() if v.type == "Real" and v.causality == "input"]
        slave.set_typed("Real", inputs, [0.25 + i for i in range(len(inputs))])
        slave.do_step(0.0, 0.1)
        assert slave.get_typed("Real", reals) == list(slave._fmu.getReal(reals))  # FMPy's own path
        assert slave.get_typed("Real", inputs) == [0.25 + i for i in range(len(inputs))]
        other = next(v.valueReference for v in slave.variables.values() if v.type != "Real")
        with pytest.raises(FmuStepError, match="fmi2GetReal"):
            slave.get_typed("Real", [other])
        assert slave.changes == 4  # the parameters set at setup, initialisation, one set, one step


def test_a_failed_call_raises_fmpys_exception():
    from rpo.systems.master.values import ValueAccess

    class _Fmu:
        component = None
        _functions = {f"fmi2{op}{k}": (lambda *a: 3) for op in ("Get", "Set")
                      for k in ("Real", "Integer", "Boolean", "String")} | {"fmi2DoStep": lambda *a: 2}

    access = ValueAccess(_Fmu())
    with pytest.raises(FMICallException, match="fmi2GetReal failed with status 3"):
        access.get("Real", [1, 2])
    with pytest.raises(FMICallException, match="fmi2DoStep failed with status 2"):
        access.do_step(0.0, 0.1)


def _rows():
    rng = np.random.default_rng(7)
    for n in range(200):
        values = rng.standard_normal(5) * 10.0 ** rng.integers(-300, 300, 5)
        yield 0.1 * n, [*values.tolist(), -0.0 if n % 3 else 0.0, float(n // 50)]
    yield 20.0, [1, True, 2.5, 0.0, -0.0, 3, False]  # integers and booleans: as the in-process text


@pytest.mark.parametrize("helper", [True, False], ids=["helper process", "in process"])
def test_the_helper_process_writes_the_same_text(tmp_path, helper):
    columns = [f"c{i}" for i in range(7)]
    csv = CsvWriter(tmp_path / "results.csv", helper=helper)
    csv.on_start(columns, 0.0, 20.0)
    assert (csv._helper is not None) == helper
    for t, row in _rows():
        csv.on_sample(t, row)
    csv.on_finish(True)
    expected = ['"time",' + ",".join(f'"{c}"' for c in columns)]
    expected += [",".join(literal(v) for v in [t, *row]) for t, row in _rows()]
    assert csv.path.read_text().splitlines() == expected
    assert csv.stamp is not None and read_results(csv.path, csv.stamp).shape == (201,)


def test_a_failed_write_in_the_helper_is_the_masters_one_line_error(tmp_path):
    lines = LineWriter(tmp_path / "results.csv")
    lines.write('"time","a"\n', "the header")
    full = os.open("/dev/full", os.O_WRONLY)  # every write there: ENOSPC
    os.dup2(full, lines._fd)  # the helper inherits the file as /dev/full
    os.close(full)
    helper = HelperWriter(lines, 2)
    with pytest.raises(OutputError, match=r"results\.csv: writing the row at t=0 s failed: .*\(ENOSPC\); "
                                          r"the file keeps its 1 whole lines"):
        for n in range(100_000):  # the helper stops at the first row; the pipe then breaks
            helper.write([0.1 * n, 1.0])
        helper.close(True)

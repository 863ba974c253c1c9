"""Value access bound once per list (readers, writers), batched CSV hand-over, FloatRow."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from rpo.systems.errors import FmuStepError
from rpo.systems.master import csv_helper
from rpo.systems.master.csv_helper import HelperWriter, literal
from rpo.systems.master.observers import CsvWriter, FloatRow, MemoryRecorder
from rpo.systems.master.slaves import open_slaves
from rpo.systems.master.values import ValueAccess
from rpo.systems.outputs import LineWriter
from rpo.systems.structure import SystemStructure


@pytest.mark.fmu
def test_bound_readers_and_writers_do_what_get_typed_and_set_typed_do(ramp_fmu):
    s = SystemStructure("bound", base_step=0.1)
    s.add("ramp", ramp_fmu, 0.1, k=2.0)
    with open_slaves(s.components) as slaves:
        slave = slaves["ramp"]
        slave.setup(0.0)
        slave.enter_initialization()
        slave.exit_initialization()
        reals = [v.valueReference for v in slave.variables.values() if v.type == "Real"]
        inputs = [v.valueReference for v in slave.variables.values() if v.type == "Real" and v.causality == "input"]
        read, write = slave.reader("Real", reals), slave.writer("Real", inputs)
        assert read.floats
        changes = slave.changes
        write([0.5 + i for i in range(len(inputs))])
        assert slave.changes == changes + 1  # a write may change the outputs: recorders read again
        slave.do_step(0.0, 0.1)
        assert read() == slave.get_typed("Real", reals) == list(slave._fmu.getReal(reals))
        assert slave.reader("Real", inputs)() == [0.5 + i for i in range(len(inputs))]
        other = next(v.valueReference for v in slave.variables.values() if v.type != "Real")
        with pytest.raises(FmuStepError, match="fmi2GetReal"):
            slave.reader("Real", [other])()


def test_bound_calls_raise_fmpys_exception_on_a_failed_status():
    class _Fmu:
        component = None
        _functions = {f"fmi2{op}{k}": (lambda *a: 3) for op in ("Get", "Set")
                      for k in ("Real", "Integer", "Boolean", "String")} | {"fmi2DoStep": lambda *a: 2}

    access = ValueAccess(_Fmu())
    with pytest.raises(FMICallException, match="fmi2GetReal failed with status 3"):
        access.getter("Real", [1, 2])()
    with pytest.raises(FMICallException, match="fmi2SetInteger failed with status 3"):
        access.setter("Integer", [1])([4])


def _helper(tmp_path, n):
    lines = LineWriter(tmp_path / "results.csv")
    lines.write(",".join(f'"c{i}"' for i in range(n)) + "\n", "the header")
    return HelperWriter(lines, n)


def test_rows_close_together_are_held_and_all_written_at_close(tmp_path, monkeypatch):
    monkeypatch.setattr(csv_helper, "BATCH_SECONDS", 3600.0)
    helper = _helper(tmp_path, 2)
    helper.write([0.0, 1.0])  # the first row: nothing handed over for an hour before it
    assert not helper._pending
    for n in range(1, 6):
        helper.write([0.1 * n, -0.0], floats=True)
    assert len(helper._pending) == 5 * (1 + 16)  # held: tag and two doubles each
    helper.close(True)
    assert (tmp_path / "results.csv").read_text().splitlines()[1:] == \
        ["0.0,1.0"] + [f"{0.1 * n!r},-0.0" for n in range(1, 6)]


def test_a_full_batch_is_handed_over_at_once(tmp_path, monkeypatch):
    monkeypatch.setattr(csv_helper, "BATCH_SECONDS", 3600.0)
    helper = _helper(tmp_path, 3)
    row_bytes = 1 + 3 * 8
    held = -(-csv_helper.BATCH_BYTES // row_bytes)  # rows that fill a batch
    helper.write([0.0, 2.0, 3.0])  # handed over at once (the first)
    for n in range(1, held):
        helper.write([0.1 * n, 2.0, 3.0])
    assert len(helper._pending) == (held - 1) * row_bytes
    helper.write([0.1 * held, 2.0, 3.0])
    assert not helper._pending
    helper.close(True)
    assert len((tmp_path / "results.csv").read_text().splitlines()) == 1 + 1 + held


def test_a_float_row_writes_the_same_text_as_a_checked_list(tmp_path):
    rows = [[0.0, -0.0, float("nan"), 1.0 / 3.0], [float("inf"), 5e-324, -1e300, 2.0]]
    texts = []
    for kind in (list, FloatRow):
        csv = CsvWriter(tmp_path / f"{kind.__name__}.csv")
        csv.on_start(["a", "b", "c", "d"], 0.0, 0.1)
        for n, row in enumerate(rows):
            csv.on_sample(0.1 * n, kind(row))
        csv.on_finish(True)
        texts.append(csv.path.read_text())
    assert texts[0] == texts[1]
    assert texts[1].splitlines()[1:] == [",".join(literal(v) for v in [0.1 * n, *row]) for n, row in enumerate(rows)]


def test_the_memory_recorder_keeps_float_rows_as_they_are():
    rec = MemoryRecorder()
    rec.on_start(["a", "b"], 0.0, 0.1)
    rec.on_sample(0.0, FloatRow([1.5, -0.0]))
    rec.on_sample(0.1, [np.float32(2.5), True])
    out = rec.result()
    assert out["a"].tolist() == [1.5, 2.5] and out["b"].tolist() == [-0.0, 1.0] and np.signbit(out["b"][0])


def test_the_helper_parses_whole_records_and_leaves_a_cut_one():
    from array import array
    import struct

    rows = [[0.0, 1.5], [0.1, -0.0]]
    data = bytearray()
    for r in rows:
        data += b"F" + array("d", r).tobytes()
    text = b"0.2,1"
    data += b"T" + struct.pack("<I", len(text)) + text
    whole = len(data)
    data += b"F" + array("d", [0.3]).tobytes()  # half a row: the pipe ended inside it
    records, used = csv_helper._records(data, 16)
    assert records == [*rows, "0.2,1"] and used == whole


def test_a_batch_of_lines_counts_as_that_many_lines(tmp_path):
    lines = LineWriter(tmp_path / "results.csv")
    lines.write('"time"\n', "the header")
    adopted = csv_helper._Adopted(str(lines.path), lines._fd, lines._size, lines.lines)
    adopted.write_lines(["0.0\n", "0.1\n", "0.2\n"], "the row at t=0 s")
    assert adopted.lines == 4 and adopted._size == len('"time"\n0.0\n0.1\n0.2\n')
    adopted.close()
    assert (tmp_path / "results.csv").read_text() == '"time"\n0.0\n0.1\n0.2\n'

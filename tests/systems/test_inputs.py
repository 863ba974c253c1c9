"""Every input from outside: one line, exit 2 (CLI) or an RpoError (API), never a traceback.

One fault-injection test per class of docs/reliability.md ("Every input gets a
one-line error"): broken FMUs, bad parameter values in an .ssd and on the command
line, bad run times and output folders, faults for unknown components, mesh files,
image strings. The CLI is called in-process (``rpo.systems.cli.main``) for speed.
"""

from __future__ import annotations

import contextlib
import io
import re
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest

import rpo
from rpo.errors import RpoError
from rpo.systems.cli import main
from rpo.systems.errors import FmuFileError, SystemStructureError
from rpo.systems.library import SYSTEMS
from rpo.systems.master.slaves import open_slaves
from rpo.systems.ssp import write_ssd
from rpo.systems.structure import Component, SystemStructure

pytestmark = pytest.mark.fmu


def cli(*args) -> tuple[int, str]:
    """Run ``rpo ARGS`` in this process: (exit status, stderr)."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            rc = main([str(a) for a in args])
        except SystemExit as exc:  # argparse's own refusals (a value that is not a number)
            rc = exc.code
    return rc, err.getvalue()


def assert_refused(rc: int, err: str, *fragments: str) -> str:
    assert rc == 2, err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.startswith("rpo: error:")]
    assert len(lines) == 1, err
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    return lines[0]


def ramp_ssd(fmu: Path, folder: Path, **params) -> Path:
    s = SystemStructure("ramp", base_step=0.1, stop_time=1.0)
    s.add("a", fmu, 0.1, **params)
    return write_ssd(s, folder / "ramp.ssd")


def rewrite_fmu(src: Path, dst: Path, drop=(), edit_md=None) -> Path:
    """Copy an FMU, leaving out members starting with ``drop`` and editing modelDescription.xml."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if any(item.filename.startswith(d) for d in drop):
                continue
            data = zin.read(item)
            if item.filename == "modelDescription.xml" and edit_md:
                data = edit_md(data.decode()).encode()
            zout.writestr(item, data)
    return dst


def _sub(pattern: str, repl: str):
    return lambda text: re.sub(pattern, repl, text, count=1)


# -- FMUs: refused before extraction and fmi2Instantiate ---------------------------------------
BROKEN_FMUS = {
    "not a zip": (lambda src, dst: dst.write_text("hello, I am not an FMU"), "not an FMU"),
    "truncated": (lambda src, dst: dst.write_bytes(src.read_bytes()[: src.stat().st_size // 2]), "not an FMU"),
    "no modelDescription": (lambda src, dst: rewrite_fmu(src, dst, drop=("modelDescription.xml",)),
                            "no modelDescription.xml"),
    "bad modelDescription": (lambda src, dst: rewrite_fmu(src, dst, edit_md=lambda t: t[: len(t) // 2]),
                             "invalid modelDescription.xml"),
    "wrong modelIdentifier": (lambda src, dst: rewrite_fmu(src, dst, edit_md=_sub(
        r'modelIdentifier="\w+"', 'modelIdentifier="Elsewhere"')), f"no binary binaries/{fmpy.platform}/Elsewhere{fmpy.sharedLibraryExtension}"),
    "no binary": (lambda src, dst: rewrite_fmu(src, dst, drop=("binaries/",)), "no binary"),
    "no resources": (lambda src, dst: rewrite_fmu(src, dst, drop=("resources/",)), "resources/ are missing"),
    "no script": (lambda src, dst: rewrite_fmu(src, dst, drop=("resources/rpo_testramp_fmu.py",)),
                  "without its script resources/rpo_testramp_fmu.py"),
    "wrong guid": (lambda src, dst: rewrite_fmu(src, dst, edit_md=_sub(r'guid="[^"]+"', 'guid="{0000-feed}"')),
                   "guid '{0000-feed}' in modelDescription.xml does not match the build's"),
}


def corrupt_member(src: Path, dst: Path) -> None:
    """Flip one byte inside a member's compressed data: the zip opens, its CRC fails."""
    data = bytearray(src.read_bytes())
    with zipfile.ZipFile(src) as z:
        info = z.getinfo("resources/rpo_testramp_fmu.py")
    data[info.header_offset + 30 + len(info.filename) + 5] ^= 0xFF  # after the 30-byte local header
    dst.write_bytes(bytes(data))


BROKEN_FMUS["corrupt member"] = (corrupt_member, "corrupt archive")


@pytest.mark.parametrize("case", sorted(BROKEN_FMUS))
def test_broken_fmu_is_one_line(case, ramp_fmu, tmp_path):
    make, fragment = BROKEN_FMUS[case]
    bad = tmp_path / "RpoTestRamp.fmu"
    make(ramp_fmu, bad)
    ssd = tmp_path / "s.ssd"
    ssd.write_text(_SSD.format(source=bad, params=""))
    rc, err = cli("run", ssd, "--no-progress", "--out", tmp_path / "out")
    assert_refused(rc, err, "RpoTestRamp.fmu", fragment)
    with pytest.raises(SystemStructureError, match=re.escape(fragment)):  # validate() lists it per component
        rpo.run(ssd, report=False)


def test_broken_fmu_never_reaches_instantiate(ramp_fmu, tmp_path):
    # without validate(): the slave itself refuses (this FMU segfaulted in fmi2Instantiate)
    bad = rewrite_fmu(ramp_fmu, tmp_path / "RpoTestRamp.fmu", drop=("resources/",))
    with pytest.raises(FmuFileError, match="resources/ are missing"):
        with open_slaves([Component("a", bad)]):
            pass


@pytest.mark.parametrize("source, fragment", [("notes.txt", "not an FMU"), ("folder", "a folder, not an .fmu")])
def test_component_source_not_an_fmu(source, fragment, tmp_path):
    (tmp_path / "notes.txt").write_text("plain text")
    (tmp_path / "folder").mkdir()
    ssd = tmp_path / "s.ssd"
    ssd.write_text(_SSD.format(source=source, params=""))
    assert_refused(*cli("run", ssd, "--no-progress"), fragment)


def test_info_of_a_broken_fmu_is_one_line(ramp_fmu, tmp_path):
    bad = rewrite_fmu(ramp_fmu, tmp_path / "RpoTestRamp.fmu", drop=("binaries/",))
    assert_refused(*cli("info", bad), f"RpoTestRamp.fmu: no binary binaries/{fmpy.platform}/RpoTestRamp")


def test_the_build_stamps_the_guid(ramp_fmu):
    with zipfile.ZipFile(ramp_fmu) as z:
        stamp = z.read("resources/guid.txt").decode().strip()
        assert f'guid="{stamp}"' in z.read("modelDescription.xml").decode()


# -- parameter values in an .ssd: all problems of the file in one line --------------------------
_SSD = """<?xml version='1.0' encoding='UTF-8'?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
  xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations" name="s" version="1.0">
  <ssd:System name="s"><ssd:Elements>
    <ssd:Component name="a" source="{source}"><ssd:ParameterBindings><ssd:ParameterBinding>
      <ssd:ParameterValues><ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>{params}
      </ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
    </ssd:Component></ssd:Elements><ssd:Connections/></ssd:System>
  <ssd:DefaultExperiment startTime="0.0" stopTime="1.0"><ssd:Annotations>
    <ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm>
      <osp:FixedStepAlgorithm baseStepSize="0.1"/></osp:Algorithm></ssc:Annotation>
  </ssd:Annotations></ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""


def _param(name: str, kind: str, value: str) -> str:
    return f'\n        <ssv:Parameter name="{name}"><ssv:{kind} value="{value}"/></ssv:Parameter>'


def test_ssd_bad_values_listed_together(ramp_fmu, tmp_path):
    params = _param("k", "Real", "abc") + _param("y0", "Integer", "2.5") + _param("mass", "Boolean", "yes") \
        + _param("fail_at", "Integer", "99999999999") + _param("y0", "Real", "nan")
    ssd = tmp_path / "s.ssd"
    ssd.write_text(_SSD.format(source=ramp_fmu, params=params))
    line = assert_refused(*cli("run", ssd, "--no-progress"), "s.ssd",
                          "parameter k (ssv:Real): expected a number, got 'abc'",
                          "parameter y0 (ssv:Integer): expected an integer, got '2.5'",
                          "parameter mass (ssv:Boolean): expected true, false, 1 or 0, got 'yes'",
                          "out of the 32-bit range", "expected a finite number, got 'nan'")
    assert line.count("line ") == 5  # each problem names its line in the file


def test_ssd_value_of_the_wrong_declared_type(shipped, tmp_path):
    # the ssv type says Real, the FMU declares gyro_seed an Integer: 2.5 is refused by validate()
    text = (SYSTEMS / "free_drift.ssd").read_text()
    text = text.replace("../build/fmus/", str(shipped("free_drift").components[0].fmu.parent) + "/")
    text = text.replace('<ssv:Parameter name="j2_on">', _param("gyro_seed", "Real", "2.5")
                        + '<ssv:Parameter name="j2_on">')
    ssd = tmp_path / "fd.ssd"
    ssd.write_text(text)
    assert_refused(*cli("run", ssd, "--no-progress"), "dynamics.gyro_seed (Integer): expected an integer, got 2.5")


# -- --set and rpo.run(set=...) --------------------------------------------------------------
@pytest.mark.parametrize("item, fragment", [
    ("dynamics.altitude_m=abc", "dynamics.altitude_m: expected a number, got 'abc'"),
    ("dynamics.altitude_m=", "expected a number, got ''"),
    ("dynamics.altitude_m=inf", "expected a finite number, got 'inf'"),
    ("dynamics.altitude_m=1,2", "a scalar takes one value"),
    ("dynamics.r_TC_H0=1,2", "dynamics.r_TC_H0: 3 elements, got 2 values"),
    ("dynamics.r_TC_H0=1,2,3,4", "3 elements, got 4 values"),
    ("dynamics.j2_on=maybe", "expected true, false, 1 or 0, got 'maybe'"),
    ("dynamics.j2_on=2", "expected true, false, 1 or 0, got '2'"),
    ("dynamics.gyro_seed=1.5", "expected an integer, got '1.5'"),
    ("dynamics.gyro_seed=4294967296", "out of the 32-bit range"),
    ("dynamics.nope=1", "unknown variable 'nope'"),
    ("dynamics=1", "--set expects COMP.VAR=VALUE"),
])
def test_bad_set_is_one_line(item, fragment, shipped, tmp_path):
    shipped("free_drift")
    assert_refused(*cli("run", "free_drift", "--no-progress", "--out", tmp_path, "--set", item), fragment)


@pytest.mark.parametrize("values, fragment", [
    ({"dynamics.r_TC_H0": [0.0, 18.0]}, "3 elements, got 2 values"),
    ({"dynamics.j2_on": 5}, "dynamics.j2_on (Boolean): expected true, false, 1 or 0, got 5"),
    ({"dynamics.gyro_seed": 2.5}, "dynamics.gyro_seed (Integer): expected an integer, got 2.5"),
    ({"dynamics.gyro_seed": 2**40}, "out of the 32-bit range"),
    ({"dynamics.altitude_m": "high"}, "dynamics.altitude_m (Real): expected a number, got 'high'"),
    ({"dynamics.altitude_m": float("nan")}, "expected a finite number"),
])
def test_bad_api_values_raise(values, fragment, shipped):
    shipped("free_drift")
    with pytest.raises(SystemStructureError, match=re.escape(fragment)):
        rpo.run("free_drift", stop_time=1.0, set=values, report=False)


def test_good_set_values_reach_the_fmu(shipped, tmp_path):
    shipped("free_drift")
    result = rpo.run("free_drift", stop_time=0.2, report=False,
                     set={"dynamics.r_TC_H0": np.array([0.0, 7.0, 0.0]), "dynamics.j2_on": 0, "dynamics.gyro_seed": 3.0})
    assert result.column("dynamics.r_TC_H")[0] == pytest.approx([0.0, 7.0, 0.0])
    rc, err = cli("run", "free_drift", "--no-progress", "--stop-time", "0.2", "--out", tmp_path,
                  "--set", "dynamics.r_TC_H0=0, 9,0", "--set", "dynamics.j2_on=FALSE", "--set", "dynamics.gyro_seed=+7")
    assert rc == 0, err
    assert "dynamics.r_TC_H[2]" in (tmp_path / "results.csv").read_text().splitlines()[0]


# -- run times, output folder, faults ------------------------------------------------------------
@pytest.mark.parametrize("args, fragment", [
    (("--stop-time", "abc"), "rpo run: argument --stop-time: invalid float value: 'abc' (see rpo run --help)"),
    (("--stop-time", "inf"), "stop time must be a finite time after the start time 0.0 s, got inf"),
    (("--stop-time", "nan"), "got nan"),
    (("--stop-time", "-5"), "got -5.0"),
    (("--stop-time", "0"), "got 0.0"),
    (("--stop-time", "0.25"), "stop time: stop time 0.25 s is not on the base-step grid"),
    (("--output-interval", "inf"), "output interval must be a finite time > 0 s, got inf"),
    (("--output-interval", "0"), "got 0.0"),
    (("--output-interval", "-1"), "got -1.0"),
    (("--output-interval", "1e-9"), "output interval 1e-09 s is shorter than the base step 0.1 s"),
    (("--output-interval", "0.15"), "output interval: stop time 0.15 s is not on the base-step grid"),
    (("--drop", "nosuch=0.5"), "RandomDrops for 'nosuch' (components: a)"),
    (("--blackout", "ghost=1:2"), "Blackout for 'ghost'"),
    (("--drop", "a=1.5"), "drop fraction must be in [0, 1], got 1.5"),
])
def test_bad_run_option_is_one_line(args, fragment, ramp_fmu, tmp_path):
    rc, err = cli("run", ramp_ssd(ramp_fmu, tmp_path), "--no-progress", "--out", tmp_path / "out", *args)
    assert_refused(rc, err, fragment)
    assert not (tmp_path / "out" / "results.csv").exists()  # refused before anything is written


def test_out_is_a_file_or_unwritable(ramp_fmu, tmp_path):
    ssd = ramp_ssd(ramp_fmu, tmp_path)
    afile = tmp_path / "taken"
    afile.write_text("mine")
    assert_refused(*cli("run", ssd, "--no-progress", "--out", afile), f"output folder {afile} is an existing file")
    assert afile.read_text() == "mine"
    assert_refused(*cli("run", ssd, "--no-progress", "--out", afile / "sub"), "cannot create output folder")
    with pytest.raises(RpoError, match="is an existing file"):
        rpo.run(ssd, out=afile, report=False)


def test_api_run_times_raise(ramp_fmu, tmp_path):
    ssd = ramp_ssd(ramp_fmu, tmp_path)
    with pytest.raises(SystemStructureError, match="got -5"):
        rpo.run(ssd, stop_time=-5, report=False)
    with pytest.raises(SystemStructureError, match="got 'soon'"):
        rpo.run(ssd, stop_time="soon", report=False)
    with pytest.raises(SystemStructureError, match="output interval must be a finite time > 0 s, got 0"):
        rpo.run(ssd, output_interval=0, report=False)
    assert rpo.run(ssd, stop_time=0.5, output_interval=0.2, report=False).time.tolist() == \
        pytest.approx([0.0, 0.2, 0.4, 0.5])


# -- mesh files and image strings --------------------------------------------------------------
@pytest.mark.parametrize("content, fragment", [
    ("hello\nworld\n", "holds no triangles"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n", "could not be read as a mesh"),
    (None, "is a folder, not a mesh file"),
])
def test_mesh_file_errors(content, fragment, tmp_path):
    from rpo.blocks.scene.target import MeshFileError, load_target

    path = tmp_path / "target.obj"
    path.mkdir() if content is None else path.write_text(content)
    with pytest.raises(MeshFileError, match=re.escape(fragment)) as info:
        load_target(path)
    assert "\n" not in str(info.value) and "target.obj" in str(info.value)


@pytest.mark.parametrize("text, fragment", [
    (None, "img_left: expected an image string, got NoneType None"),
    ("", "empty image string"),
    ("not base64 !!", "not base64 text (13 bytes, starting b'not base64 !!')"),
    ("aGVsbG8gd29ybGQ=", "bad signature b'hello wo'"),
])
def test_image_string_errors(text, fragment):
    from rpo.blocks.errors import PortError
    from rpo.blocks.imagecodec import decode_image

    with pytest.raises(PortError, match=re.escape(fragment)) as info:
        decode_image(text, "img_left")
    assert "\n" not in str(info.value)



def test_export_out_is_one_line(shipped, tmp_path):
    shipped("free_drift")
    (tmp_path / "taken").write_text("mine")
    (tmp_path / "folder.ssp").mkdir()
    assert_refused(*cli("export", "free_drift", "--out", tmp_path / "taken" / "x.ssp"), "is an existing file")
    assert_refused(*cli("export", "free_drift", "--out", tmp_path / "folder.ssp"), "cannot write", "Is a directory")

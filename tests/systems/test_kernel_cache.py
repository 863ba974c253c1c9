"""The kernel cache's first-run message and ``rpo build``'s warm-up (issue 13.6)."""

from __future__ import annotations

from pathlib import Path

import pytest

from rpo.systems import cli, kernel_cache, kernel_warmup

MAIN_JOB = ["build/fmus/RpoDynamics.fmu", "RpoCamera.fmu", "RpoEstimator.fmu", "RpoController.fmu"]


@pytest.fixture
def markers(tmp_path, monkeypatch) -> Path:
    """Markers in a folder of their own; the numba cache itself (and its kernels) stay where they are."""
    monkeypatch.setattr(kernel_cache, "cache_dir", lambda: tmp_path)
    return tmp_path


def test_cold_until_a_run_marks_the_fmus_kernels_warm(markers):
    cold = kernel_cache.cold_kernels(MAIN_JOB)
    # the camera's renderer kernels, rasteriser and texture bake; the dynamics' and controller's kernels
    assert {p.name for p in cold} == {"kernels.py", "raster_kernels.py", "texture.py"} and len(cold) == 5
    kernel_cache.mark_warm(["RpoDynamics.fmu"])
    assert len(kernel_cache.cold_kernels(MAIN_JOB)) == 4  # only the dynamics' kernels are warm
    assert kernel_cache.cold_kernels(["x/RpoDynamics.fmu"]) == []
    kernel_cache.mark_warm(MAIN_JOB)
    assert kernel_cache.cold_kernels(MAIN_JOB) == []
    assert kernel_cache.cold_kernels(["Unknown.fmu"]) == []  # no kernels: nothing to compile


def test_another_numba_cache_or_changed_source_is_cold_again(markers, monkeypatch, tmp_path):
    source = tmp_path / "kernels.py"
    source.write_text("x = 1\n")
    monkeypatch.setitem(kernel_cache.KERNELS, "Mine.fmu", (source,))
    kernel_cache.mark_warm(["Mine.fmu"])
    assert kernel_cache.cold_kernels(["Mine.fmu"]) == []
    source.write_text("x = 2\n")  # new code: numba compiles it again
    assert kernel_cache.cold_kernels(["Mine.fmu"]) == [source]
    kernel_cache.mark_warm(["Mine.fmu"])
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "elsewhere"))
    assert kernel_cache.numba_cache_dir() == tmp_path / "elsewhere"
    assert kernel_cache.cold_kernels(["Mine.fmu"]) == [source]


@pytest.mark.fmu
def test_a_first_run_says_it_compiles_and_a_second_does_not(markers, shipped, tmp_path, capsys):
    shipped("free_drift")
    args = ["run", "free_drift", "--stop-time", "1", "--no-progress"]
    assert cli.main([*args, "--out", str(tmp_path / "a")]) == 0
    first = capsys.readouterr().err  # information lines go to stderr, beside "rpo: running"
    assert "first run of this code here: numba compiles its kernels into" in first
    assert cli.main([*args, "--out", str(tmp_path / "b")]) == 0
    assert "first run" not in capsys.readouterr().err


def test_build_warms_the_kernels_once(markers, monkeypatch, capsys):
    runs = []

    def fake_run(system, **kwargs):
        runs.append((system, kwargs))
        kernel_cache.mark_warm(MAIN_JOB)

    monkeypatch.setattr("rpo.systems.api.run", fake_run)
    cli._warm_kernels(None)
    assert runs == [("proximity", {"stop_time": 10.0, "report": False, "fmu_dir": None})]
    assert "compiling the numba kernels into" in capsys.readouterr().out
    cli._warm_kernels(None)
    assert len(runs) == 1 and "already compiled" in capsys.readouterr().out


class _FakeHelper:
    """A helper process that has already ended: exit 0, or 1 with a message for ``failing`` blocks."""

    started: list[list[str]] = []

    def __init__(self, argv, **kwargs):
        self.blocks = argv[3:]
        _FakeHelper.started.append(self.blocks)
        self.returncode = 1 if "controller" in self.blocks else 0

    def communicate(self, timeout=None):
        return "", ("Traceback ...\nValueError: boom" if self.returncode else "")


def test_the_cold_kernels_compile_in_two_processes_and_a_failure_is_named(markers, monkeypatch):
    _FakeHelper.started = []
    monkeypatch.setattr(kernel_warmup.subprocess, "Popen", _FakeHelper)
    failures = kernel_warmup.warm_side_by_side(kernel_warmup.helper_groups(MAIN_JOB))
    # the camera alone, the dynamics and the controller together; the estimator has no kernels
    assert _FakeHelper.started == [["camera"], ["dynamics", "controller"]]
    assert failures == ["compiling the dynamics, controller kernels failed (exit 1): ValueError: boom"]
    _FakeHelper.started = []
    kernel_cache.mark_warm(["RpoController.fmu"])
    assert kernel_warmup.warm_side_by_side(kernel_warmup.helper_groups(MAIN_JOB)) == []
    assert _FakeHelper.started == [["camera"], ["dynamics"]]  # only what is still cold
    kernel_cache.mark_warm(["RpoCamera.fmu"])
    _FakeHelper.started = []
    # the dynamics alone: a helper would only add its start-up, the run compiles it
    assert kernel_warmup.helper_groups(MAIN_JOB) == []
    assert kernel_warmup.warm_side_by_side([]) == [] and _FakeHelper.started == []


def test_the_helpers_first_calls_run_each_block_and_refuse_an_unknown_one():
    # with the cache of this machine, warm: this checks the calls, not the compile time
    for block in ("camera", "dynamics", "controller"):
        kernel_warmup._first_calls(block)
    with pytest.raises(ValueError, match="no kernels to warm for block 'estimator'"):
        kernel_warmup._first_calls("estimator")


@pytest.mark.fmu
def test_a_run_that_builds_its_fmus_says_so_and_not_that_it_compiles(markers, shipped, tmp_path, capsys, monkeypatch):
    # building an FMU instantiates its block, which compiles the kernels: the run then loads them
    from rpo.fmus import build

    structure = shipped("free_drift")
    monkeypatch.setattr(build, "stale_fmus", lambda fmus, out_dir=None: [Path(f) for f in fmus])
    monkeypatch.setattr(build, "build_all", lambda *a, **k: [])  # the FMUs are built already: no 30 s here
    helpers = []
    monkeypatch.setattr(kernel_warmup, "warm_side_by_side", lambda groups: helpers.append(groups) or [])
    assert cli.main(["run", "free_drift", "--stop-time", "1", "--no-progress", "--out", str(tmp_path / "a")]) == 0
    err = capsys.readouterr().err
    assert f"rpo: building the FMUs ({structure.components[0].fmu.name} missing or older than the code" in err
    assert "first run" not in err and helpers == []


def test_the_helpers_know_every_fmu_with_kernels():
    # two tables name the FMUs with kernels: the markers' (kernel_cache) and the helpers' (kernel_warmup)
    assert set(kernel_warmup.BLOCKS) == set(kernel_cache.KERNELS)
    assert sorted(b for group in kernel_warmup.GROUPS for b in group) == sorted(kernel_warmup.BLOCKS.values())


@pytest.mark.fmu
def test_the_python_api_compiles_a_cold_cache_on_both_cores_as_the_command_does(markers, shipped, tmp_path,
                                                                                 capsys, monkeypatch):
    import rpo

    shipped("proximity")
    helpers = []
    monkeypatch.setattr(kernel_warmup, "warm_side_by_side", lambda groups: helpers.append(groups) or [])
    rpo.run("proximity", stop_time=0.2, report=False, progress=True)
    assert helpers == [[["camera"], ["dynamics", "controller"]]]  # the camera beside the other two
    assert "first run of this code here: numba compiles its kernels into" in capsys.readouterr().err
    rpo.run("proximity", stop_time=0.2, report=False)  # the run marked them warm
    assert len(helpers) == 1
    helpers.clear()
    monkeypatch.setattr(kernel_cache, "cold_kernels", lambda fmus: list(fmus))  # cold again
    rpo.run("proximity", stop_time=0.2, report=False, warm_kernels=False)  # what campaign workers do
    assert helpers == []

"""The kernel cache's first-run message and ``rpo build``'s warm-up (issue 13.6)."""

from __future__ import annotations

from pathlib import Path

import pytest

from rpo.systems import cli, kernel_cache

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

"""Where FMUs are built: a checkout's build/fmus, a named folder, or the per-user cache."""

from __future__ import annotations

import os

import pytest

import rpo
from rpo.fmus import build, locations


@pytest.fixture
def clean_env(monkeypatch):
    for name in ("RPO_FMU_DIR", "RPO_CACHE_DIR"):
        monkeypatch.delenv(name, raising=False)
    return monkeypatch


def test_checkout_builds_into_build_fmus(clean_env):
    assert locations.in_checkout()
    assert locations.fmu_dir() == locations.REPO / "build" / "fmus" == build.DEFAULT_OUT


def test_named_folder_wins(clean_env, tmp_path):
    clean_env.setenv("RPO_FMU_DIR", str(tmp_path / "env"))
    assert locations.fmu_dir() == tmp_path / "env"
    assert locations.fmu_dir(tmp_path / "arg") == tmp_path / "arg"


def test_installed_uses_the_versioned_user_cache(clean_env, tmp_path):
    clean_env.setattr(locations, "in_checkout", lambda: False)
    clean_env.setenv("HOME", str(tmp_path))
    assert locations.fmu_dir() == tmp_path / ".cache" / "rpo-cosim" / "fmus" / rpo.__version__
    clean_env.setenv("RPO_CACHE_DIR", str(tmp_path / "c"))
    assert locations.fmu_dir() == tmp_path / "c" / "fmus" / rpo.__version__


@pytest.mark.parametrize("age, rebuilt", [(-10.0, True), (+10.0, False)])
def test_ensure_built_rebuilds_only_stale_fmus_of_its_folder(monkeypatch, tmp_path, age, rebuilt):
    calls = []
    monkeypatch.setattr(build, "build_all", lambda folder: calls.append(folder) or [folder / "X.fmu"])
    fmu = tmp_path / "RpoDynamics.fmu"
    fmu.write_bytes(b"")
    newest = build.source_mtime()
    os.utime(fmu, (newest + age, newest + age))
    elsewhere = tmp_path / "other" / "Missing.fmu"  # not the project's folder: never built
    assert bool(build.ensure_built([fmu, elsewhere], tmp_path)) is rebuilt
    assert calls == ([tmp_path.resolve()] if rebuilt else [])

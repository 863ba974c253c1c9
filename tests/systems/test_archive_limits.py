"""Archive extraction limits: a zip bomb is refused before anything is written."""

from __future__ import annotations

import tempfile
import zipfile

import pytest

from rpo.systems import cli
from rpo.systems.archives import ArchiveLimits, check_archive
from rpo.systems.errors import SystemStructureError
from rpo.systems.library import SYSTEMS
from rpo.systems.ssp import read_system

MB = 1 << 20


@pytest.fixture
def private_tmp(tmp_path, monkeypatch):
    folder = tmp_path / "tmpdir"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


def zip_bomb(path, megabytes: int = 200):
    """A valid .ssp plus ``megabytes`` of zeros that deflate about 1000-fold."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.write(SYSTEMS / "free_drift.ssd", "SystemStructure.ssd")
        with archive.open("resources/zeros.bin", "w", force_zip64=True) as member:
            chunk = bytes(MB)
            for _ in range(megabytes):
                member.write(chunk)
    return path


def test_an_ssp_zip_bomb_is_refused_before_extraction(tmp_path, private_tmp):
    bomb = zip_bomb(tmp_path / "bomb.ssp")
    assert bomb.stat().st_size < MB  # 200 MB in under 1 MB
    with pytest.raises(SystemStructureError, match=r"bomb.ssp: member 'resources/zeros.bin' expands \d+-fold"):
        read_system(bomb)
    assert list(private_tmp.iterdir()) == []  # the extraction folder went with the refusal


def test_the_command_line_refuses_a_zip_bomb_in_one_line(tmp_path, private_tmp, capsys):
    bomb = zip_bomb(tmp_path / "bomb.ssp", megabytes=20)
    assert cli.main(["run", str(bomb), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("rpo: error: bomb.ssp: member 'resources/zeros.bin' expands")
    assert list(private_tmp.iterdir()) == []


def _archive(tmp_path, members: int, size: int) -> zipfile.ZipFile:
    path = tmp_path / "a.zip"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as archive:
        for i in range(members):
            archive.writestr(f"m{i}", bytes(size))
    return zipfile.ZipFile(path)


def test_total_size_and_member_count_limits(tmp_path):
    limits = ArchiveLimits(max_total_bytes=10_000, max_members=5)
    with _archive(tmp_path, 5, 2_000) as ok:
        check_archive(ok, "ok.zip", limits)  # at the limits: accepted
    with _archive(tmp_path, 6, 10) as many:
        with pytest.raises(SystemStructureError, match="many.zip: archive has 6 members, more than the limit of 5"):
            check_archive(many, "many.zip", limits)
    with _archive(tmp_path, 2, 5_001) as big:
        with pytest.raises(SystemStructureError, match="archive expands to 10002 bytes, more than the limit"):
            check_archive(big, "big.zip", limits)


def test_the_project_fmus_are_well_within_the_limits(shipped):
    for component in shipped("proximity").components:
        with zipfile.ZipFile(component.fmu) as archive:
            check_archive(archive, component.fmu.name)
            assert sum(m.file_size for m in archive.infolist()) < 10 * MB

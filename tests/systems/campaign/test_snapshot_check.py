"""A campaign's FMU snapshot against the code that runs it (``--resume`` after the code changed)."""

from __future__ import annotations

import re
import shutil
import zipfile

import pytest

from rpo.systems.campaign.errors import CampaignError
from rpo.systems.campaign.snapshot_check import check_snapshot, interface


def _rewrite(src, dst, old: str, new: str) -> None:
    """Copy an FMU with one string of its modelDescription replaced."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                assert old in text
                data = text.replace(old, new, 1).encode()
            zout.writestr(item, data)


def test_an_unchanged_snapshot_passes_and_a_changed_one_is_named(tiny, tmp_path):
    built = tiny[1]
    fmu = built / "RpoDynamics.fmu"
    snap = tmp_path / "fmus"
    snap.mkdir()
    shutil.copy(fmu, snap / fmu.name)
    check_snapshot(snap, built)  # the same build: nothing to say

    name = sorted(interface(fmu))[0]
    _rewrite(fmu, snap / fmu.name, f'name="{name}"', 'name="an_old_parameter"')
    with pytest.raises(CampaignError, match=rf"RpoDynamics\.fmu: built from other rpo code.*'{re.escape(name)}' is new"):
        check_snapshot(snap, built)


def test_a_moved_value_reference_is_named(tiny, tmp_path):
    built = tiny[1]
    fmu = built / "RpoDynamics.fmu"
    variables = interface(fmu)
    name, (vr, _, _) = next((n, v) for n, v in sorted(variables.items()) if v[0] > 0)
    snap = tmp_path / "fmus"
    snap.mkdir()
    _rewrite(fmu, snap / fmu.name, f'name="{name}" valueReference="{vr}"', f'name="{name}" valueReference="{vr + 100000}"')
    with pytest.raises(CampaignError, match=rf"'{re.escape(name)}' was .* vr={vr + 100000} and is now .* vr={vr}"):
        check_snapshot(snap, built)

"""Dispersion campaigns: many runs of one system with dispersed parameters, on Dask.

``rpo campaign FILE`` (``docs/campaigns.md``) or, from Python::

    from rpo.systems.campaign import CampaignOptions, read_table, run_campaign
    table, meta = read_table(run_campaign("campaign.toml", CampaignOptions(workers=2)))

The names below load on first use, so ``rpo --help`` does not import scipy or Dask.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_API = {
    "CampaignError": "rpo.systems.campaign.errors",
    "CampaignOptions": "rpo.systems.campaign.execute",
    "run_campaign": "rpo.systems.campaign.execute",
    "rerun": "rpo.systems.campaign.execute",
    "Campaign": "rpo.systems.campaign.spec",
    "load_campaign": "rpo.systems.campaign.spec",
    "read_table": "rpo.systems.campaign.table",
}

__all__ = list(_API)


def __getattr__(name: str) -> Any:
    if name in _API:
        return getattr(import_module(_API[name]), name)
    raise AttributeError(f"module 'rpo.systems.campaign' has no attribute {name!r}")

"""Errors of dispersion campaigns."""

from __future__ import annotations

from rpo.errors import RpoError

__all__ = ["CampaignError"]


class CampaignError(RpoError, ValueError):
    """A campaign file or a campaign folder is wrong (one line per problem)."""

"""Shared fixtures: a coarse in-vitro case, built once per test session."""

from __future__ import annotations

import pytest

import airwayfsi as af
from airwayfsi.config import config_from_dict

COARSE = {"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}}


@pytest.fixture(scope="session")
def coarse_case() -> af.Case:
    """The in-vitro case of Table 1 on a coarse mesh (a few thousand dofs)."""
    return af.build_case(config_from_dict(COARSE))

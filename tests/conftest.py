"""Shared fixtures: a coarse in-vitro case, built once per test session."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest

import airwayfsi as af
from airwayfsi.config import config_from_dict

COARSE = {"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}}


@pytest.fixture(scope="session", autouse=True)
def _cache_in_tmp(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """Keep the compliance-operator cache out of the user's home during tests."""
    old = os.environ.get("AIRWAYFSI_CACHE_DIR")
    os.environ["AIRWAYFSI_CACHE_DIR"] = str(tmp_path_factory.mktemp("cache"))
    yield
    if old is None:
        os.environ.pop("AIRWAYFSI_CACHE_DIR", None)
    else:
        os.environ["AIRWAYFSI_CACHE_DIR"] = old


@pytest.fixture(scope="session")
def coarse_case() -> af.Case:
    """The in-vitro case of Table 1 on a coarse mesh (a few thousand dofs)."""
    return af.build_case(config_from_dict(COARSE))

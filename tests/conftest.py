"""Shared fixtures. Tests under tests/data read the real benchmark data and skip when it is absent."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
_CANDIDATES = [os.environ.get("PROFOCUS_DATA"), str(REPO.parent / "shared" / "data")]


def _find_data() -> Path | None:
    for c in _CANDIDATES:
        if c and (Path(c) / "mp3d" / "connectivity").is_dir():
            return Path(c)
    return None


DATA = _find_data()


@pytest.fixture(scope="session")
def data_root() -> Path:
    """The real benchmark data folder (PROFOCUS_DATA, else ../shared/data beside the repo)."""
    if DATA is None:
        pytest.skip(
            "real benchmark data not found: set PROFOCUS_DATA to a folder laid out as ../shared/data "
            "(mp3d/connectivity, r2r, reverie, navgpt) to run the data tests"
        )
    return DATA


@pytest.fixture(autouse=True)
def _fresh_structured_methods():
    """Each test negotiates structured methods afresh: ``auto`` remembers them per endpoint for the
    process, and a fake server of a later test may get a port an earlier one used."""
    yield
    import sys

    structured = sys.modules.get("profocus_graph.models.structured")
    if structured is not None:
        structured.forget_negotiated_methods()

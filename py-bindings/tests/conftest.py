"""Shared fixtures of wheelgym's Python tests."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def configs_dir() -> Path:
    """The repository's configs/ folder."""
    return REPO / "configs"

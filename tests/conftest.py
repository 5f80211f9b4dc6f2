"""Shared fixtures: the read-only reference data and the torch device for tests."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """../shared/data relative to the repository root; tests using it skip when it is absent."""
    path = Path(__file__).resolve().parents[1].parent / "shared" / "data"
    if not path.is_dir():
        pytest.skip("../shared/data absent")
    return path


@pytest.fixture(scope="session")
def device() -> str:
    """Tests run on CPU; the device is a fixture so GPU runs can override it in one place."""
    return "cpu"

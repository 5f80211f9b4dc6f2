"""Shared fixtures: the read-only reference data and the torch device for tests."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """../shared/data relative to the repository root; tests using it skip when it is absent."""
    path = Path(__file__).resolve().parents[1].parent / "shared" / "data"
    if not path.is_dir():
        pytest.skip("../shared/data absent")
    return path


DEVICES = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])


@pytest.fixture(scope="session", params=DEVICES)
def device(request) -> str:
    """Every test that takes it runs on the CPU, and again on CUDA where a GPU is present."""
    return request.param


@pytest.fixture(scope="module")
def one_torch_thread():
    """One torch thread for a module: tiny networks build in 3 ms on one thread, 600 ms when
    torch's pool fights a busy CPU."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)

"""Shared fixtures. Real KITTI extracts live in ../shared/data beside the repository."""

from __future__ import annotations

from pathlib import Path

import pytest

SHARED_DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


@pytest.fixture
def shared_data() -> Path:
    """Path of ../shared/data; skips the test when it is absent (users will not have it)."""
    if not (SHARED_DATA / "kitti00_first16").is_dir():
        pytest.skip("../shared/data (real KITTI extracts) is not present")
    return SHARED_DATA

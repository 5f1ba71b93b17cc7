"""Shared fixtures."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from hypothesis import settings

# CI runs the same examples every time: a red build is reproducible, never luck.
settings.register_profile("deterministic", derandomize=True, deadline=None)
settings.load_profile("deterministic")

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def config_copy(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A private copy of configs/ selected through $CHUTE_CONFIGS, to break on purpose."""
    dst = tmp_path / "configs"
    shutil.copytree(REPO / "configs", dst)
    monkeypatch.setenv("CHUTE_CONFIGS", str(dst))
    return dst

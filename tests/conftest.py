"""Shared fixtures: where the read-only shared data lives."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "paper_fig2.geojson"


@pytest.fixture(scope="session")
def shared() -> Path:
    """../shared beside the checkout (CI has it); tests needing it fail loudly if it is missing."""
    path = ROOT.parent / "shared"
    assert path.is_dir(), f"{path} is missing: the shared data set must sit beside the checkout"
    return path


@pytest.fixture(scope="session")
def paper_scene_path() -> Path:
    return EXAMPLE

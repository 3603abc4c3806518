"""Shared fixtures: the data files the tests read, all inside the repository."""

from pathlib import Path

import pytest

from tests.paths import EXAMPLE


@pytest.fixture(scope="session")
def paper_scene_path() -> Path:
    return EXAMPLE

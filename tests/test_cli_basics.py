"""The command line's own options: --version reads the one version the package declares."""

from importlib.metadata import version

import pytest

from mission.cli import main


def test_version_is_the_installed_distributions(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"mission-gen {version('mission-gen')}"

"""--target-share: the shortest mission whose written files localize the share asked for.

The r = 5 m mission (the paper's fixed resolution) is the reference; the chosen mission is
planned and written through the CLI, and `mission-gen localize --mission` measures its files.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mission.cli import main
from planning.target import Candidate, candidates, resolutions, search, spacings


def _plan(tmp_path: Path, scene: Path, name: str, *flags: str, capsys) -> dict:
    assert main([str(scene), "-o", str(tmp_path / f"{name}.plan"), "--json", *flags]) == 0
    return json.loads(capsys.readouterr().out)


def _localize(scene: Path, files: list[str], capsys) -> dict:
    assert main(["localize", str(scene), "--mission", *files, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def _files(report: dict) -> list[str]:
    return [f for s in report["mission"]["sorties"] for f in s["files"]]


def test_target_share_099_is_at_most_055_of_the_r5_mission(
    tmp_path: Path, paper_scene_path: Path, capsys
) -> None:
    fixed = _plan(tmp_path, paper_scene_path, "r5", "--resolution", "5", capsys=capsys)
    chosen = _plan(tmp_path, paper_scene_path, "t", "--target-share", "0.99", capsys=capsys)
    target = chosen["target"]
    assert target["reached"]
    assert chosen["resolution_m"] == target["chosen"]["resolution_m"] > 5.0
    length, reference = chosen["mission"]["length_m"], fixed["mission"]["length_m"]
    assert length <= 0.55 * reference, (length, reference)
    measured = _localize(paper_scene_path, _files(chosen), capsys)
    assert measured["localizable_share"] >= 0.99
    assert measured["localizable_share"] == pytest.approx(target["chosen"]["share"])
    # Every coarser candidate tried first fell short of the target.
    assert all(c["share"] < 0.99 for c in target["tried"][:-1])
    print(f"r = 5: {reference:.0f} m; target: {length:.0f} m, {measured['localizable_share']:.4f}")


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--target-share", "1.5"], "--target-share 1.5: must be a share in (0, 1]"),
        (["--target-share", "0"], "--target-share 0: must be a share in (0, 1]"),
        (["--target-share", "0.9", "--beacon", "none"], "--target-share: needs a beacon"),
    ],
)
def test_bad_target_share_is_one_line_and_exit_2(
    tmp_path: Path, paper_scene_path: Path, capsys, flags: list[str], message: str
) -> None:
    out = tmp_path / "bad.plan"
    assert main([str(paper_scene_path), "-o", str(out), *flags]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert not list(tmp_path.iterdir())


def test_candidates_are_whole_lanes_per_cell_coarsest_first() -> None:
    assert resolutions(25.0, 5.0) == [25.0, 12.5, 25.0 / 3, 6.25, 5.0]
    assert resolutions(25.0, 7.0) == [25.0, 12.5, 25.0 / 3, 7.0]
    assert resolutions(10.0, 20.0) == [10.0]
    assert spacings(25.0, 5.0) == [25.0, 12.5, 6.25]
    assert spacings(5.0, 5.0) == [5.0]
    assert candidates(25.0, 12.5, fixed_spacing=True) == [(25.0, None), (12.5, None)]


def test_search_stops_at_the_first_candidate_reaching_the_share() -> None:
    # A made-up model: share grows as r and spacing fall, length as r falls.
    def evaluate(r: float, every: float | None) -> Candidate:
        assert every is not None
        return Candidate(r, every, 1000.0 / r, 1.0 - r * every / 1000.0)

    choice = search(candidates(20.0, 5.0), 0.95, evaluate)
    assert choice.reached
    assert (choice.chosen.resolution_m, choice.chosen.beacon_every_m) == (10.0, 5.0)
    assert [(c.resolution_m, c.beacon_every_m) for c in choice.tried] == [
        (20.0, 20.0), (20.0, 10.0), (20.0, 5.0), (10.0, 10.0), (10.0, 5.0),
    ]  # fmt: skip
    missed = search(candidates(20.0, 5.0), 1.0, evaluate)
    assert not missed.reached
    assert missed.chosen.share == max(c.share for c in missed.tried)

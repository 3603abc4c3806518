"""`mission-gen sweep`: ranges, the same rows with --jobs 1, --jobs 2 and a Dask cluster, the
Pareto front, a recommendation that `plan` confirms, the picture, and one line + exit 2."""

from __future__ import annotations

import contextlib
import io
import itertools
import json
import shlex
import sys

import numpy as np
import pytest

from mission.cli import main
from mission.cli.sweep import CELL_SIZES, SEEDS
from mission.sweep.choose import pareto, recommend
from mission.sweep.run import Row

# small: three cell sizes >= 40 m of the paper's scene, two reproducible planners (~1 s each)
# the paper's skipped mixed cells leave some nodes unlocalized at these sizes (with cover none)
SWEEP = ("--cell-size", "40:60:10", "--planner", "greedy", "dfs", "--mixed", "skip")


def run(capsys, *argv: str) -> tuple[int, str, str]:
    try:
        rc = main(["sweep", *argv])
    except SystemExit as exc:  # argparse's usage errors
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture(scope="module")
def serial_report(paper_scene_path) -> dict:
    """The --jobs 1 report of SWEEP (module scope: run once, compared with the others)."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["sweep", str(paper_scene_path), *SWEEP, "--json"]) == 0
    return json.loads(out.getvalue())


def test_ranges_include_the_end_on_the_grid():
    assert CELL_SIZES("10:60:5") == tuple(float(v) for v in range(10, 61, 5))
    assert CELL_SIZES("10:25:10") == (10.0, 20.0)
    assert CELL_SIZES("0.1:0.3:0.1") == (0.1, 0.2, 0.3)
    assert CELL_SIZES("25") == (25.0,)
    assert SEEDS("0:4:2") == (0, 2, 4)


@pytest.mark.parametrize(
    "flag, value",
    [
        ("--cell-size", "10:60:0"),
        ("--cell-size", "60:10:5"),
        ("--cell-size", "10:60"),
        ("--cell-size", "a:60:5"),
        ("--cell-size", "0"),
        ("--resolution", "1:2:0.0001"),
        ("--seed", "0:3:0.5"),
        ("--target-share", "1.5"),
        ("--jobs", "0"),
        ("--plot", "sweep.pdf"),
    ],
)
def test_bad_options_one_line_exit_2(capsys, paper_scene_path, flag, value):
    rc, out, err = run(capsys, str(paper_scene_path), flag, value)
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and flag in err and value in err


def test_table_marks_the_pareto_rows_and_recommends(capsys, paper_scene_path, serial_report):
    rc, out, err = run(capsys, str(paper_scene_path), *SWEEP)
    assert rc == 0 and err == ""  # no progress bar: stderr is not a terminal
    lines = out.splitlines()
    body = lines[2 : 2 + len(serial_report["rows"])]
    marked = [line.startswith("*") for line in body]
    assert marked == [r["pareto"] for r in serial_report["rows"]] and any(marked)
    assert "No combination reaches a localizable share of 99.0 %" in out


def test_jobs_2_and_a_dask_cluster_give_the_jobs_1_table(capsys, paper_scene_path, serial_report):
    distributed = pytest.importorskip("distributed")
    rc, out, err = run(capsys, str(paper_scene_path), *SWEEP, "--json", "--jobs", "2")
    assert rc == 0 and json.loads(out) == serial_report
    cluster = distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    )
    try:
        address = cluster.scheduler_address
        rc, out, err = run(capsys, str(paper_scene_path), *SWEEP, "--json", "--scheduler", address)
    finally:
        cluster.close()
    assert rc == 0, err
    assert json.loads(out) == serial_report
    assert len(serial_report["rows"]) == 6 and all(
        r["problem"] is None for r in serial_report["rows"]
    )


def test_the_recommended_plan_reaches_its_target(capsys, paper_scene_path, tmp_path):
    target = 0.95
    rc, out, err = run(
        capsys, str(paper_scene_path), *SWEEP, "--json", "--target-share", str(target)
    )
    assert rc == 0
    report = json.loads(out)
    rec = report["recommendation"]
    row = rec["row"]
    assert row["localizable_share"] >= target
    reaching = [r for r in report["rows"] if r["localizable_share"] >= target]
    assert row["complete_length_m"] == min(r["complete_length_m"] for r in reaching)
    # plan, run as the sweep prints it, measures the same share
    words = shlex.split(rec["command"])
    assert words[:2] == ["mission-gen", "plan"]
    plan_out = tmp_path / "rec.plan"
    assert main([*words[1:], "-o", str(plan_out), "--json"]) == 0
    planned = json.loads(capsys.readouterr().out)
    assert planned["localization"]["localizable_share"] >= target
    assert planned["complete"]["length_m"] == pytest.approx(row["complete_length_m"])


def test_no_row_reaching_the_target_is_said(capsys, paper_scene_path):
    argv = ("--cell-size", "60", "--mixed", "skip", "--json", "--target", "1")
    rc, out, _ = run(capsys, str(paper_scene_path), *argv)
    assert rc == 0
    rec = json.loads(out)["recommendation"]
    assert rec["row"] is None and rec["command"] is None and rec["best_share"] < 1


def test_a_combination_that_cannot_be_planned_is_a_row_with_its_problem(capsys, paper_scene_path):
    rc, out, err = run(capsys, str(paper_scene_path), "--cell-size", "60", "5000")
    assert rc == 0, err
    problems = [line for line in out.splitlines() if line.startswith("cell 5000 m")]
    assert len(problems) == 1 and "larger than the area" in problems[0]


def test_best_warns_that_it_is_not_reproducible(capsys, paper_scene_path):
    rc, _, err = run(capsys, str(paper_scene_path), "--cell-size", "60", "--planner", "best")
    assert rc == 0 and "best" in err and "differ" in err


def test_without_dask_scheduler_is_one_line_naming_the_extra(capsys, paper_scene_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    rc, out, err = run(capsys, str(paper_scene_path), "--scheduler", "tcp://127.0.0.1:8786")
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and "mission-gen[dask]" in err


@pytest.mark.parametrize(
    "address, problem", [("nonsense", "not a scheduler address"), ("tcp://127.0.0.1:1", "connect")]
)
def test_a_scheduler_that_is_not_there_is_one_line(
    capsys, paper_scene_path, monkeypatch, address, problem
):
    pytest.importorskip("distributed")
    monkeypatch.setattr("mission.sweep.run.DASK_CONNECT_S", 2)
    rc, out, err = run(capsys, str(paper_scene_path), "--cell-size", "60", "--scheduler", address)
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and address in err and problem in err


@pytest.mark.parametrize("suffix", [".png", ".svg"])
def test_plot_draws_length_and_share(capsys, paper_scene_path, tmp_path, suffix):
    picture = tmp_path / f"sweep{suffix}"
    sweep = ("--cell-size", "50", "60", "--planner", "greedy", "dfs")
    rc, _, err = run(capsys, str(paper_scene_path), *sweep, "--plot", str(picture))
    assert rc == 0, err
    if suffix == ".svg":
        text = picture.read_text()
        assert "<svg" in text and text.count("<path") > 10
        return
    import matplotlib.image

    pixels = matplotlib.image.imread(picture)[..., :3]
    assert pixels.shape[0] > 100 and pixels.shape[1] > 100
    coloured = np.ptp(pixels, axis=2) > 0.2  # the lines, not the grey axes and text
    assert coloured.mean() > 0.001


def _row(length: float | None, share: float | None, cell: float = 50.0) -> Row:
    return Row(cell, 5.0, "greedy", "scan", 0, length, 1.0, 1, share, 0.0)


def test_pareto_front_against_every_pair():
    rng = np.random.default_rng(3)
    rows = [_row(float(a), float(b)) for a, b in rng.integers(0, 6, size=(40, 2))]
    rows.append(_row(None, None))
    front = pareto(rows)
    for i, r in enumerate(rows[:-1]):
        dominated = any(
            o.complete_length_m <= r.complete_length_m
            and o.localizable_share >= r.localizable_share
            and (o.complete_length_m, o.localizable_share)
            != (r.complete_length_m, r.localizable_share)
            for o in rows[:-1]
        )
        assert front[i] == (not dominated)
    assert not front[-1]


def test_recommendation_needs_the_target_with_every_seed():
    rows = [
        Row(c, 5.0, "greedy", "scan", s, length, 1.0, 1, share, 0.0)
        for (c, length), (s, share) in itertools.product(
            [(20.0, 3.0), (40.0, 2.0)], [(0, 0.995), (1, 0.98)]
        )
    ]
    rows[1] = Row(20.0, 5.0, "greedy", "scan", 1, 3.0, 1.0, 1, 0.991, 0.0)  # 20 m: both reach
    rec = recommend(rows, 0.99)
    assert rec.row is not None and rec.row.cell_size == 20.0 and rec.row.seed == 1
    assert recommend(rows, 0.999).row is None
    rows[0] = Row(20.0, 5.0, "greedy", "scan", 0, problem="cannot")  # 20 m fails with seed 0
    assert recommend(rows, 0.99).row is None

"""Where `plan` writes: never over an input, into a directory, and no stale sorties left."""

import hashlib
import shutil
from pathlib import Path

from mission.cli import main

FAST = ["--cell-size", "50", "--resolution", "50"]


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_geojson_output_never_overwrites_the_input(tmp_path, paper_scene_path):
    area = tmp_path / "area.geojson"
    shutil.copy(paper_scene_path, area)
    before = digest(area)
    assert main([str(area), *FAST, "--format", "geojson", "plan"]) == 0
    assert digest(area) == before
    assert (tmp_path / "area.mission.geojson").is_file() and (tmp_path / "area.plan").is_file()
    assert main([str(area), *FAST, "-o", str(area), "--format", "geojson"]) == 0
    assert digest(area) == before


def test_output_into_a_directory(tmp_path, paper_scene_path):
    out = tmp_path / "out"
    out.mkdir()
    assert main([str(paper_scene_path), *FAST, "-o", str(out)]) == 0
    assert [p.name for p in out.iterdir()] == ["paper_fig2.plan"]


def test_a_new_split_removes_the_sorties_of_an_earlier_run(tmp_path, paper_scene_path, capsys):
    target = tmp_path / "z.plan"
    # 20 then 40 items a sortie: five sorties, then two
    assert main([str(paper_scene_path), *FAST, "--max-items", "20", "-o", str(target)]) == 0
    many = sorted(p.name for p in tmp_path.glob("z_*.plan"))
    assert len(many) > 3
    unrelated = tmp_path / "z_notes.plan"
    unrelated.write_text("kept")
    assert main([str(paper_scene_path), *FAST, "--max-items", "40", "-o", str(target)]) == 0
    fewer = sorted(p.name for p in tmp_path.glob("z_*.plan") if p != unrelated)
    assert len(many) > len(fewer) > 1
    assert fewer == [f"z_{k}.plan" for k in range(1, len(fewer) + 1)]
    assert "removed" in capsys.readouterr().err
    assert main([str(paper_scene_path), *FAST, "-o", str(target)]) == 0
    assert sorted(p.name for p in tmp_path.glob("z*.plan")) == ["z.plan", "z_notes.plan"]
    assert unrelated.read_text() == "kept"

"""A big .plan is written compact (the C encoder), a small one indented; both read back alike."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

from mission.formats import read_mission
from mission.formats.plan import COMPACT_ABOVE, dumps_plan
from tests.test_formats_files import _mission


def test_big_plan_is_compact_small_one_indented_and_both_round_trip(tmp_path: Path) -> None:
    small = _mission()
    waypoint = small.items[3]
    items = (*small.items[:3], *[waypoint] * 2000, *small.items[3:])
    big = replace(small, items=items)
    for mission, compact in ((small, False), (big, True)):
        text = dumps_plan(mission)
        assert ("\n" in text.rstrip("\n")) is not compact
        doc = json.loads(text)
        assert (len(json.dumps(doc, separators=(",", ":"))) > COMPACT_ABOVE) is compact
        (tmp_path / "m.plan").write_text(text)
        assert read_mission(tmp_path / "m.plan") == mission

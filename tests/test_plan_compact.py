"""A big .plan is written compact (the C encoder), a small one indented; both read back alike."""

from __future__ import annotations

import json
import math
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


def test_an_item_table_writes_the_text_its_items_as_a_tuple_write() -> None:
    """The writer reads an ItemTable's columns, a tuple item by item: the same bytes, compact
    and indented (NaN yaw as null, a non-default autoContinue, -0.0 kept)."""
    from mission.model import ItemTable

    small = _mission()
    p = small.items[3].params
    odd = replace(small.items[3], autocontinue=False, params=(-0.0, p[1], p[2], math.nan, *p[4:]))
    for items in (small.items, (*small.items[:3], *[small.items[3], odd] * 1000)):
        as_tuple = replace(small, items=tuple(items))
        as_table = replace(small, items=ItemTable.of(items))
        assert dumps_plan(as_table) == dumps_plan(as_tuple)
        assert as_table == as_tuple

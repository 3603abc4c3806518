"""Paths searched in ellipse windows (large visibility graphs) are as short as the whole graph's."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

import planning.freepaths as fp
from geo.scene import load_scene
from planning.freepaths import FreePaths, length
from planning.workspace import Workspace
from tests.paths import MUMBAI


@pytest.fixture(scope="module")
def city_free() -> shapely.Geometry:
    """C_free of the OpenStreetMap quarter, 3 m clearance: hundreds of obstacle corners."""
    scene = load_scene(MUMBAI, area_from_bounds=30.0)
    ws = Workspace.from_scene(scene, scene.frame(), 3.0)
    return max(getattr(ws.free, "geoms", [ws.free]), key=lambda p: p.area)


def _pairs(space: shapely.Geometry, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Random points of the space, in pairs that are not in straight sight of each other."""
    rng = np.random.default_rng(7)
    x0, y0, x1, y1 = space.bounds
    pts = rng.uniform([x0, y0], [x1, y1], (20 * count, 2))
    pts = pts[shapely.contains_xy(space, pts[:, 0], pts[:, 1])]
    a, b = pts[0::2][: count * 4], pts[1::2][: count * 4]
    blocked = ~FreePaths(space).clear(a, b)
    return a[blocked][:count], b[blocked][:count]


def test_windowed_paths_are_the_shortest(city_free, monkeypatch) -> None:
    a, b = _pairs(city_free, 12)
    assert len(a) == 12
    whole = FreePaths(city_free)
    assert len(whole.nodes) > 100
    expected = [whole.path(p, q) for p, q in zip(a, b)]
    monkeypatch.setattr(fp, "WINDOW_NODES", 0)  # every search in windows
    windowed = FreePaths(city_free)
    got = [windowed.path(p, q) for p, q in zip(a, b)]
    assert "edges" not in vars(windowed)  # the whole visibility graph was never built
    for w, e in zip(got, expected):
        assert (w is None) == (e is None)
        if w is not None:
            assert length(w) == pytest.approx(length(e), rel=1e-9, abs=1e-9)
            assert np.array_equal(w[[0, -1]], e[[0, -1]])
            assert windowed.clear(w[:-1], w[1:]).all()  # every leg inside C_free

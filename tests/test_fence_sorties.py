"""Sortie fences made all at once (sortie_fences) are the fences each sortie gets alone: the
batch's spatial indexes keep every sortie to its own legs and every ring to its own vertices,
even where sorties fly the same legs home."""

from __future__ import annotations

import numpy as np
import shapely

from mission.build import fence as fence_module
from mission.build.fence import FENCE_MARGIN_M, sortie_fence, sortie_fences
from tests.test_fence import AREA, scattered_triangles

CLEARANCE = 3.0


def _paths() -> list[np.ndarray]:
    """Three sorties from home at (0, 0) along the clear lanes between the triangles' rows (20 m
    from the nearest): a loop round a row (a hole that holds triangles), a loop below it that
    shares its last leg home, and a zigzag; then a sortie that never leaves home."""
    loop = [(0, 0), (-120, 0), (-120, 60), (120, 60), (120, 0), (0, 0)]
    below = [(0, 0), (0, -60), (120, -60), (120, 0), (0, 0)]
    zigzag = [(0, 0), (0, -60), (-120, -60), (-120, -120), (120, -120), (120, -60), (0, -60)]
    return [np.array(p, dtype=float) for p in (loop, below, zigzag + [(0, 0)], [(0, 0)])]


def test_sorties_fenced_together_get_the_fences_they_get_alone() -> None:
    obstacles = np.array(scattered_triangles(), dtype=object)
    room = shapely.difference(AREA, shapely.union_all(obstacles))
    paths = _paths()
    together = sortie_fences(paths, room, obstacles, CLEARANCE)
    assert together[-1] is None  # no leg, no fence
    assert len(together[0].exclusion) >= 1  # the row the loop flies round
    for path, fence in zip(paths[:-1], together[:-1]):
        alone = sortie_fence(path, room, obstacles, CLEARANCE)
        assert fence is not None and alone is not None
        assert len(fence.exclusion) == len(alone.exclusion)
        for a, b in zip([*fence.inclusion, *fence.exclusion], [*alone.inclusion, *alone.exclusion]):
            assert a.equals_exact(b, 0.0)
        line = shapely.LineString(path)
        assert fence.inclusion[0].covers(line.buffer(FENCE_MARGIN_M - 0.01))
        assert all(e.distance(line) >= FENCE_MARGIN_M - 0.01 for e in fence.exclusion)
        for t in obstacles[shapely.intersects(obstacles, fence.inclusion[0])]:
            assert any(e.covers(t) for e in fence.exclusion)


def test_sorties_beyond_one_batch_get_the_fences_of_a_single_batch(monkeypatch) -> None:
    obstacles = np.array(scattered_triangles(), dtype=object)
    room = shapely.difference(AREA, shapely.union_all(obstacles))
    paths = _paths() * 3  # twelve sorties, four batches of three
    whole = sortie_fences(paths, room, obstacles, CLEARANCE)
    monkeypatch.setattr(fence_module, "_BATCH_SORTIES", 3)
    batched = sortie_fences(paths, room, obstacles, CLEARANCE)
    assert len(batched) == len(paths) and batched[-1] is None
    for a, b in zip(whole, batched):
        assert (a is None) == (b is None)
        if a is not None:
            pairs = zip([*a.inclusion, *a.exclusion], [*b.inclusion, *b.exclusion], strict=True)
            assert all(p.equals_exact(q, 0.0) for p, q in pairs)


def test_sorties_fenced_in_worker_processes_get_the_fences_fenced_here(monkeypatch) -> None:
    import mission.pool

    obstacles = np.array(scattered_triangles(), dtype=object)
    room = shapely.difference(AREA, shapely.union_all(obstacles))
    paths = _paths() * 2  # eight sorties, eight batches of one: two workers
    here = sortie_fences(paths, room, obstacles, CLEARANCE)
    monkeypatch.setattr(fence_module, "_BATCH_SORTIES", 1)
    monkeypatch.setattr(mission.pool, "MIN_BATCHES", 4)
    monkeypatch.setattr(mission.pool, "cores", lambda: 2)
    monkeypatch.setattr(mission.pool, "can_fork", lambda: True)  # pytest-xdist runs threads
    pooled = sortie_fences(paths, room, obstacles, CLEARANCE)
    assert len(pooled) == len(paths) and pooled[-1] is None
    for a, b in zip(here, pooled, strict=True):
        assert (a is None) == (b is None)
        if a is not None:
            pairs = zip([*a.inclusion, *a.exclusion], [*b.inclusion, *b.exclusion], strict=True)
            assert all(p.equals_exact(q, 0.0) for p, q in pairs)


def test_paths_touch_as_the_legs_one_by_one_do_even_at_the_reach() -> None:
    """Polygons at the reach of a path to within a nanometre, and far inside or beyond it: the
    pieces decide the sure ones, the legs one by one those at the reach; every answer is the one
    of shapely.dwithin of the polygon and each leg of its own path (not another sortie's)."""
    reach = 2.0
    zigzag = np.array([(0.0, 0.0), (10.0, 0.0), (10.0, 5.0), (0.0, 5.0), (0.0, 10.0)] * 8)
    zigzag[:, 0] += np.repeat(np.arange(8) * 20.0, 5)
    other = zigzag + (0.0, 30.0)
    paths = fence_module.Paths.of([zigzag, other], reach)
    above = zigzag[:, 1].max()
    triangles, whose = [], []
    for gap in (0.5, reach - 1e-9, reach, reach + 1e-9, 3.0, 30.0):
        for x in np.arange(-2.0, 160.0, 5.0):  # some right above a corner of the path
            y = above + gap
            triangles.append(shapely.Polygon([(x, y), (x + 4, y), (x + 2, y + 3)]))
            whose.append(0)
    polys = np.array(triangles, dtype=object)
    whose = np.array(whose)
    legs = shapely.linestrings(np.stack([zigzag[:-1], zigzag[1:]], axis=1))
    expect = np.array([shapely.dwithin(p, legs, reach).any() for p in polys])
    assert expect.any() and not expect.all()
    assert (paths.touched(polys, whose) == expect).all()
    assert not paths.touched(polys, whose + 1)[expect].any()  # the other sortie flies 30 m off

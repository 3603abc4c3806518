"""trigger_positions (legs at once, polylines in lockstep) fires where the one-trigger-at-a-time
circle-exit loop fires, on random polylines."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.build.beacon import batch_trigger_positions, flown_corners, trigger_positions


def one_at_a_time(points: np.ndarray, every: float) -> np.ndarray:
    """Each trigger: where the polyline leaves the circle of radius `every` round the last one."""
    last = points[0]
    fired = [last]
    for a, b in zip(points[:-1], points[1:]):
        d = b - a
        dd = float(d @ d)
        while dd > 0:
            w = a - last
            half_b, c = float(d @ w), float(w @ w) - every * every
            t = (-half_b + math.sqrt(max(half_b * half_b - dd * c, 0.0))) / dd
            if t > 1.0:
                break
            last = a + t * d
            fired.append(last)
            a, d = last, b - last
            dd = float(d @ d)
    return np.array(fired)


@settings(max_examples=200, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    count=st.integers(1, 30),
    every=st.sampled_from([0.7, 2.5, 5.0, 13.0]),
    scale=st.sampled_from([1.0, 10.0, 60.0]),
)
def test_same_triggers_as_one_at_a_time(seed, count, every, scale):
    """Random real coordinates (an exact tie, a leg ending right on a trigger distance, may fall
    either way by a rounding and is left out); legs turning back on themselves included."""
    points = np.random.default_rng(seed).uniform(-scale, scale, size=(count, 2))
    got, want = trigger_positions(points, every), one_at_a_time(points, every)
    assert got.shape == want.shape
    np.testing.assert_allclose(got, want, atol=1e-6)


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), every=st.sampled_from([0.7, 5.0, 13.0]))
def test_lockstep_fires_as_each_polyline_alone(seed, every):
    """Polylines of different lengths walked together, among them flown corners (runs of short
    arc legs, more than a window of them within reach) and single points, fire exactly as each
    walked alone (which test_same_triggers_as_one_at_a_time checks against the plain loop)."""
    rng = np.random.default_rng(seed)
    lines = [rng.uniform(-40, 40, size=(int(rng.integers(1, 40)), 2)) for _ in range(5)]
    lanes = np.cumsum(rng.choice([-5.0, 5.0, 10.0], size=(30, 2)), axis=0)
    lines.append(flown_corners(lanes, 2.0).reshape(-1, 2))
    for got, line in zip(batch_trigger_positions(lines, every), lines):
        assert got.tobytes() == batch_trigger_positions([line], every)[0].tobytes()

"""3D geometry of the fishing net: ray directions, cap slots, capacity, the cage test."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import Delaunay

from socs_mj.control.geometry import base, net
from socs_mj.core.rays import sphere_directions

SPANS = [180.0, 240.0, 270.0]


@pytest.mark.parametrize("count", [8, 26, 32, 64])
def test_sphere_directions_are_unit_and_cover_the_sphere(count):
    rays = sphere_directions(count)
    assert rays.shape == (count, 3)
    np.testing.assert_allclose(np.linalg.norm(rays, axis=1), 1.0)
    assert abs(rays.mean(axis=0)).max() < 0.05  # no side of the sphere is favoured
    probes = sphere_directions(4000)
    gap = np.arccos(np.clip(probes @ rays.T, -1, 1)).min(axis=1).max()
    assert gap < 2.8 / math.sqrt(count)  # every direction has a ray nearby
    assert rays[0, 2] > 0.8 and rays[-1, 2] < -0.8  # up and down are covered


@pytest.mark.parametrize("span_deg", SPANS)
@pytest.mark.parametrize("n", [4, 7, 12, 16, 20])
def test_cap_slots_lie_on_the_cap_behind_the_mouth(n, span_deg):
    span = math.radians(span_deg)
    centre, forward, radius = np.array([5.0, 4.0, 3.0]), np.array([1.0, 1.0, 0.5]), 1.3
    slots = net.cap_slots(centre, forward, radius, n, span)
    assert slots.shape == (n, 3)
    offsets = slots - centre
    np.testing.assert_allclose(np.linalg.norm(offsets, axis=1), radius)
    polar = np.arccos(np.clip(-(offsets @ forward) / (radius * np.linalg.norm(forward)), -1, 1))
    assert polar.min() == pytest.approx(0.0, abs=1e-9)  # one robot on the back pole
    assert polar.max() == pytest.approx(span / 2)  # the rim closes the mouth's edge
    assert len(np.unique(slots.round(9), axis=0)) == n


def test_ring_counts_follow_the_circumference():
    counts = net.ring_counts(16, math.radians(240))
    assert counts[0] == 1 and sum(counts) == 16
    assert len(counts) >= 3


@pytest.mark.parametrize("span_deg", SPANS)
@pytest.mark.parametrize("n", [6, 12, 16])
def test_net_radius_gives_the_asked_spacing(n, span_deg):
    span = math.radians(span_deg)
    radius = net.net_radius(n, 0.9, span)
    slots = net.cap_slots(np.zeros(3), np.array([0.0, 1.0, 0.0]), radius, n, span)
    gaps = np.linalg.norm(slots[:, None] - slots[None], axis=2)
    np.fill_diagonal(gaps, np.inf)
    assert gaps.min(axis=1).max() == pytest.approx(0.9)


def test_region_volume_limits():
    r = 2.0
    ball = 4 / 3 * math.pi * r**3
    assert net.region_volume(r, 2 * math.pi) == pytest.approx(ball)  # closed: the ball
    assert net.region_volume(r, math.pi) == pytest.approx(ball / 2)  # hemisphere
    assert net.region_volume(0.0, math.pi) == 0.0
    # 240 degrees: the cut cap has height r (1 + cos 120) = r / 2
    cut = math.pi * (r / 2) ** 2 * (3 * r - r / 2) / 3
    assert net.region_volume(r, math.radians(240)) == pytest.approx(ball - cut)


def _spacing_radius_by_bisection(n: int, spacing: float, span: float) -> float:
    """The cap radius at which the laid-out slots' widest nearest-neighbour gap is
    `spacing`, found from the slots themselves rather than from net_radius."""
    lo, hi = 0.01, 20.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        slots = net.cap_slots(np.zeros(3), np.array([1.0, 0.0, 0.0]), mid, n, span)
        gaps = np.linalg.norm(slots[:, None] - slots[None], axis=2)
        np.fill_diagonal(gaps, np.inf)
        lo, hi = (mid, hi) if gaps.min(axis=1).max() < spacing else (lo, mid)
    return 0.5 * (lo + hi)


def test_capacity_by_hand():
    """C(n) is the room of the hull of the net's robots, shrunk by a robot and a fish
    radius: checked by Monte Carlo volume (Delaunay), the radius found by bisection on
    the laid-out slots, neither from the functions under test."""
    span, n, r, s_p = math.radians(240), 16, 0.15, 0.15
    inner = _spacing_radius_by_bisection(n, 1.4, span) - r - s_p
    slots = net.cap_slots(np.zeros(3), np.array([0.0, 0.0, 1.0]), inner, n, span)
    rng = np.random.default_rng(0)
    box = rng.uniform(slots.min(axis=0), slots.max(axis=0), size=(400_000, 3))
    inside = Delaunay(slots).find_simplex(box) >= 0
    volume = inside.mean() * np.prod(slots.max(axis=0) - slots.min(axis=0))
    expected = 0.6 * volume / (4 / 3 * math.pi * s_p**3)
    assert net.capacity(n, 1.4, r, s_p, span) == pytest.approx(expected, rel=0.02)
    assert expected > 100


def test_a_few_robots_hold_far_less_than_their_ball():
    span = math.radians(240)
    ball = net.region_volume(net.net_radius(6, 1.4, span) - 0.3, span)
    held = net.capacity(6, 1.4, 0.15, 0.15, span) * (4 / 3 * math.pi * 0.15**3) / 0.6
    assert held < 0.5 * ball  # six robots span a hull far inside the cap's ball


def test_capacity_grows_with_the_net_and_is_zero_below_three():
    span = math.radians(240)
    values = [net.capacity(n, 1.4, 0.15, 0.15, span) for n in range(1, 21)]
    assert values[:2] == [0, 0]
    assert all(a <= b for a, b in zip(values[2:], values[3:], strict=False))
    assert base.smallest_flock(20, values[9], lambda n: values[n - 1]) <= 10


def test_radius_for_load_is_clipped_and_monotone():
    span = math.radians(240)
    lo, hi = net.net_radius(12, 0.8, span), net.net_radius(12, 1.4, span)
    radii = [
        net.radius_for_load(q, 12, base.Sizing(0.8, 1.4, 0.15, 0.15, span))
        for q in range(0, 400, 20)
    ]
    assert radii[0] == pytest.approx(lo) and radii[-1] == pytest.approx(hi)
    assert all(a <= b for a, b in zip(radii, radii[1:], strict=False))


def test_inside_net_is_the_region_behind_the_mouth():
    span, forward = math.radians(240), np.array([1.0, 0.0, 0.0])
    robots = net.cap_slots(np.zeros(3), forward, 1.0, 16, span)
    points = np.array([[0.0, 0, 0], [-0.5, 0, 0], [0.45, 0, 0], [0.9, 0, 0], [0, 0, 1.5]])
    np.testing.assert_array_equal(net.inside_net(points, robots), [True, True, True, False, False])
    assert not net.inside_net(points, robots[:3]).any()  # three robots enclose nothing


def test_frame_is_orthonormal_and_keeps_the_side_axis_level():
    for forward in ([1.0, 0, 0], [0.3, -0.7, 0.4], [0, 0, 1.0], [0, 0, -2.0]):
        axes = net.frame(np.array(forward))
        np.testing.assert_allclose(axes @ axes.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(axes[2], np.array(forward) / np.linalg.norm(forward))
        assert abs(axes[0, 2]) < 1e-12


def test_turn_toward_is_bounded():
    current = np.array([1.0, 0.0, 0.0])
    turned = net.turn_toward(current, np.array([0.0, 1.0, 1.0]), 0.1)
    assert np.linalg.norm(turned) == pytest.approx(1.0)
    assert math.acos(turned @ current) == pytest.approx(0.1)
    np.testing.assert_allclose(
        net.turn_toward(current, np.array([2.0, 0.1, 0]), 0.5)[1:],
        [0.05 / math.hypot(1, 0.05) * 1, 0],
        atol=0.01,
    )
    behind = net.turn_toward(current, -current, 0.2)
    assert math.acos(np.clip(behind @ current, -1, 1)) == pytest.approx(0.2)

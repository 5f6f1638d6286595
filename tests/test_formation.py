"""Arc geometry, the caged region and the capacity C(n) (socs_mj.control.geometry.arc)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from socs_mj.control.geometry import arc as formation
from socs_mj.control.geometry.base import Sizing, smallest_flock

SPAN_240 = math.radians(240.0)
# paper_fig8: D_Rmax 1.2, S_p 0.15, robot radius 0.15, arc span 240 degrees.
FIG8 = {"d_rmax": 1.2, "safety_radius": 0.15, "robot_radius": 0.15, "span": SPAN_240}


def relative_angles(slots: np.ndarray, centre: np.ndarray, reference: float) -> np.ndarray:
    """Slot angles around `centre`, relative to `reference`, wrapped to (-pi, pi]."""
    offset = slots - centre
    angles = np.arctan2(offset[:, 1], offset[:, 0]) - reference
    return np.angle(np.exp(1j * angles))


@pytest.mark.parametrize("n", [3, 5, 11])
@pytest.mark.parametrize("span_deg", [180.0, 240.0, 270.0])
def test_arc_radius_and_neighbour_spacing_are_inverse(n, span_deg):
    span = math.radians(span_deg)
    for spacing in (0.6, 0.9, 1.2):
        radius = formation.arc_radius(n, spacing, span)
        assert formation.neighbour_spacing(n, radius, span) == pytest.approx(spacing, rel=1e-12)
    for radius in (0.5, 2.0):
        spacing = formation.neighbour_spacing(n, radius, span)
        assert formation.arc_radius(n, spacing, span) == pytest.approx(radius, rel=1e-12)


@pytest.mark.parametrize("span_deg", [180.0, 240.0, 270.0])
@pytest.mark.parametrize("heading", [0.0, 1.0, -2.5, math.pi])
def test_arc_slots_geometry(span_deg, heading):
    span, n, radius = math.radians(span_deg), 7, 1.7
    centre = np.array([3.0, -2.0])
    slots = formation.arc_slots(centre, heading, radius, n, span)
    assert slots.shape == (n, 2)
    np.testing.assert_allclose(np.linalg.norm(slots - centre, axis=1), radius, rtol=1e-12)
    chords = np.linalg.norm(np.diff(slots, axis=0), axis=1)
    np.testing.assert_allclose(chords, formation.neighbour_spacing(n, radius, span), rtol=1e-12)
    # Seen from the back of the arc the slots run evenly from -span/2 to +span/2.
    behind = relative_angles(slots, centre, heading + math.pi)
    np.testing.assert_allclose(behind, span * (np.arange(n) / (n - 1) - 0.5), atol=1e-12)
    # The mouth (the gap between the two tips) is centred on the heading.
    tips = relative_angles(slots[[0, -1]], centre, heading)
    assert tips[0] == pytest.approx(-tips[1], abs=1e-12)
    assert 2 * math.pi - (abs(tips[0]) + abs(tips[1])) == pytest.approx(span, abs=1e-12)
    assert abs(tips[0]) == pytest.approx(formation.mouth_half_angle(span), abs=1e-12)
    # ... so the slots, on average, lie opposite the heading.
    mean = (slots - centre).mean(axis=0)
    direction = math.atan2(mean[1], mean[0])
    assert np.angle(np.exp(1j * (direction - heading - math.pi))) == pytest.approx(0.0, abs=1e-12)


def test_region_area_limits():
    for radius in (0.5, 1.0, 2.3):
        assert formation.region_area(radius, 2 * math.pi) == pytest.approx(math.pi * radius**2)
        assert formation.region_area(radius, math.pi) == pytest.approx(math.pi * radius**2 / 2)
    assert formation.region_area(0.0, SPAN_240) == 0.0
    assert formation.region_area(1.0, SPAN_240) < math.pi


def expected_capacity(n: int) -> int:
    """C(n) from the module docstring's formula, written out by hand."""
    span, s_p, r = SPAN_240, 0.15, 0.15
    radius = 1.2 / (2 * math.sin(span / (n - 1) / 2))
    inner = radius - r - s_p
    area = inner**2 / 2 * (span + math.sin(2 * math.pi - span))
    return math.floor(0.6 * area / (math.pi * s_p**2))


@pytest.mark.parametrize(("n", "literal"), [(5, 17), (6, 29), (11, 143)])
def test_capacity_paper_fig8_by_hand(n, literal):
    assert formation.capacity(n, **FIG8) == expected_capacity(n) == literal


def test_capacity_is_monotone_and_zero_below_three():
    values = [formation.capacity(n, **FIG8) for n in range(1, 30)]
    assert values[:2] == [0, 0]
    assert all(b > a for a, b in zip(values[2:], values[3:], strict=False))


def initial_flock_size(count: int, q_min: int) -> int:
    return smallest_flock(count, q_min, lambda n: formation.capacity(n, **FIG8))


def test_initial_flock_size():
    assert initial_flock_size(11, 20) == 6
    assert formation.capacity(5, **FIG8) < 20 <= formation.capacity(6, **FIG8)
    assert initial_flock_size(11, 0) == formation.MIN_FLOCK
    assert initial_flock_size(11, 10_000) == 11
    assert initial_flock_size(4, 144) == 4


def test_radius_for_load_is_clipped_and_monotone():
    n, d_rmin, d_rmax = 6, 0.6, 1.2
    lo = formation.arc_radius(n, d_rmin, SPAN_240)
    hi = formation.arc_radius(n, d_rmax, SPAN_240)
    radii = [
        formation.radius_for_load(load, n, Sizing(d_rmin, d_rmax, 0.15, 0.15, SPAN_240))
        for load in range(0, 200)
    ]
    assert radii[0] == pytest.approx(lo)
    assert radii[-1] == pytest.approx(hi)
    assert all(lo - 1e-12 <= r <= hi + 1e-12 for r in radii)
    assert all(b >= a for a, b in zip(radii, radii[1:], strict=False))
    assert len({round(r, 9) for r in radii}) > 10  # it really opens between the limits
    # In between the limits, the cage of that radius holds the load.
    load = 12
    radius = formation.radius_for_load(load, n, Sizing(d_rmin, d_rmax, 0.15, 0.15, SPAN_240))
    assert lo < radius < hi
    inner = formation.inner_radius(radius, 0.15, 0.15)
    held = formation.PACKING * formation.region_area(inner, SPAN_240) / (math.pi * 0.15**2)
    assert held == pytest.approx(load)


@pytest.mark.parametrize("gap", [0.3, 0.5, 0.95, np.nan])
def test_the_arcs_spacing_rule_is_its_gaps_in_band(gap):
    """ArcGeometry.spacing_within, in one pass, decides as its gaps' band test does (a NaN
    gap passes)."""
    from socs_mj.config import load_scenario
    from socs_mj.control.geometry import geometry_for
    from socs_mj.control.geometry.base import gaps_in_band

    geometry = geometry_for(load_scenario("paper_fig8"))
    xy = np.array([[0.0, 0.0], [0.5, 0.0], [0.5 + gap, 0.0], [1.5, 0.2]])
    want = gaps_in_band(geometry.neighbour_gaps(xy), 0.4, 0.9)
    assert geometry.spacing_within(xy, 0.4, 0.9) == want

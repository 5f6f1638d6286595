"""Arc formation geometry: slots, the caged region and the capacity C(n).

The flock is a circular arc of radius R_F spanning `span` radians, centred on the
back of the flock so that its open side (the mouth) faces the heading. Robots sit
at equal angular steps on the arc, so the spacing between neighbours is the chord
``d = 2 R_F sin(step / 2)`` with ``step = span / (n - 1)``.

Capacity. The caged region is the disc of radius R_F minus the circular segment
cut off by the chord across the mouth; its area is ``R^2 / 2 (span + sin(mouth))``
with ``mouth = 2 pi - span``. A particle needs a disc of its safety radius S_p, and
loose particles fill that region with packing density ``PACKING`` (between random
loose packing and hexagonal packing). The cage's inner radius is the arc radius
minus a robot radius and one safety radius. Connectivity allows neighbours to be at
most D_Rmax apart, so the largest cage of n robots has ``R_F = R(n, D_Rmax)``::

    C(n) = floor(PACKING * A(R(n, D_Rmax) - r_robot - S_p) / (pi S_p^2))

D_Rmin bounds the arc from the other side: the flock never closes tighter than
``R(n, D_Rmin)``, and between the two it opens as far as the particles it holds
require (`working_radius`).

Initial flock size. The paper forms the flock from D_Rmin and D_Rmax; it must also
cage Q_min particles, so ``n0 = min{n >= 3 : C(n) >= Q_min}`` (at most N).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit

from socs_mj.control.geometry.base import (
    MIN_FLOCK,
    PACKING,
    FormationGeometry,
    Sizing,
    cage_count,
    within_spacing,
)
from socs_mj.control.state import Formation
from socs_mj.core.geometry import point_in_polygon
from socs_mj.core.vec import clamp, float_rows, squared_distance

SPACING_SLACK = 0.05  # m the widest arc's slots stay under D_Rmax: robots lag their slots


def arc_step(n: int, span: float) -> float:
    """Angle between neighbouring slots."""
    return span / (n - 1)


def arc_radius(n: int, spacing: float, span: float) -> float:
    """Arc radius at which n robots are `spacing` apart (chord) on an arc of `span`."""
    return spacing / (2.0 * math.sin(arc_step(n, span) / 2.0))


def neighbour_spacing(n: int, radius: float, span: float) -> float:
    """Chord between neighbouring slots of an arc of n robots."""
    return 2.0 * radius * math.sin(arc_step(n, span) / 2.0)


def region_area(radius: float, span: float) -> float:
    """Area of the disc minus the segment beyond the mouth's chord."""
    if radius <= 0.0:
        return 0.0
    return 0.5 * radius**2 * (span + math.sin(2.0 * math.pi - span))


def inner_radius(radius: float, robot_radius: float, safety_radius: float) -> float:
    """Radius of the cage particles can use inside an arc of `radius`."""
    return max(radius - robot_radius - safety_radius, 0.0)


def capacity(n: int, d_rmax: float, safety_radius: float, robot_radius: float, span: float) -> int:
    """C(n): particles an arc of n robots can cage at its widest (module docstring)."""
    if n < MIN_FLOCK:
        return 0
    return cage_holds(arc_radius(n, d_rmax, span), safety_radius, robot_radius, span)


def cage_holds(radius: float, safety_radius: float, robot_radius: float, span: float) -> int:
    """Particles an arc of `radius` cages (C(n) is this at the widest arc)."""
    r_in = inner_radius(radius, robot_radius, safety_radius)
    return cage_count(region_area(r_in, span), math.pi * safety_radius**2)


def radius_for_load(load: int, n: int, sizing: Sizing) -> float:
    """Smallest arc radius whose cage holds `load` particles, within the spacing limits."""
    s, span = sizing.safety_radius, sizing.span
    needed_area = load * math.pi * s**2 / PACKING
    r_in = math.sqrt(2.0 * needed_area / (span + math.sin(2.0 * math.pi - span)))
    return within_spacing(r_in + sizing.robot_radius + s, n, sizing, arc_radius)


@functools.lru_cache(maxsize=64)
def _slot_offsets(n: int, span: float) -> np.ndarray:
    """Slot angles relative to the back of the arc (cached: the arc is laid every tick)."""
    offsets = np.zeros(1) if n == 1 else span * (np.arange(n) / (n - 1) - 0.5)
    offsets.flags.writeable = False
    return offsets


def arc_slots(center: np.ndarray, heading: float, radius: float, n: int, span: float) -> np.ndarray:
    """(n, 2) slot positions of an arc around `center` whose mouth faces `heading`."""
    points = np.empty((n, 2))
    _arc_points(
        np.asarray(center, dtype=float), heading + math.pi, _slot_offsets(n, span), radius, points
    )
    return points


@njit(cache=True)
def _arc_points(centre, back, offsets, radius, points):
    """Fill `points` with the slots at `offsets` from the back, compiled: numpy's dozen
    calls on a few slots were most of laying the arc (and numba's return of a new
    array costs more than filling the caller's). libm's cos and sin, as numpy's on
    contiguous arrays here (numpy's strided loops differ)."""
    for i in range(len(offsets)):
        angle = back + offsets[i]
        points[i, 0] = centre[0] + radius * np.cos(angle)
        points[i, 1] = centre[1] + radius * np.sin(angle)


def mouth_half_angle(span: float) -> float:
    """Half the angle of the open side."""
    return math.pi - span / 2.0


# ------------------------------------------------------------- deformation
#
# A deformed flock keeps its arc's span but lays it on an ellipse: semi-axis
# `along` on the heading, `across` sideways (Figure 5). A circle is the case
# along == across. Robots sit at equal arc length, so neighbour spacing is
# the arc's length over n - 1 (a chord a little shorter). The cage is the circle's
# region stretched by the same affine map, so its area scales by along*across/R^2.

ARC_SAMPLES = 65  # points an elliptic arc is measured on


def _ellipse_arc(along: float, across: float, span: float) -> tuple[np.ndarray, np.ndarray]:
    """Sample points (local frame: x on the heading) and their cumulative arc length."""
    theta = math.pi + span * (np.linspace(0.0, 1.0, ARC_SAMPLES) - 0.5)
    points = np.stack([along * np.cos(theta), across * np.sin(theta)], axis=1)
    length = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
    return points, length


def ellipse_arc_length(along: float, across: float, span: float) -> float:
    """Length of the elliptic arc of `span` centred on the back."""
    return float(_ellipse_arc(along, across, span)[1][-1])


def shape_slots(
    center: np.ndarray, heading: float, along: float, across: float, n: int, span: float
) -> np.ndarray:
    """(n, 2) slots at equal arc length on the (possibly deformed) arc around `center`."""
    if n < 2 or abs(along - across) < 1e-9:
        return arc_slots(center, heading, across, n, span)
    points, length = _ellipse_arc(along, across, span)
    targets = np.linspace(0.0, length[-1], n)
    local = np.stack(
        [np.interp(targets, length, points[:, 0]), np.interp(targets, length, points[:, 1])], 1
    )
    c, s = math.cos(heading), math.sin(heading)
    return np.asarray(center)[None, :2] + local @ np.array([[c, s], [-s, c]])


def shape_area(along: float, across: float, robot_radius: float, safety_radius: float, span):
    """Area particles can use inside a deformed arc (the stretched circle's region)."""
    inset = robot_radius + safety_radius
    a, b = max(along - inset, 0.0), max(across - inset, 0.0)
    return 0.5 * a * b * (span + math.sin(2.0 * math.pi - span))


def stretched_along(load: int, n: int, across: float, sizing: Sizing) -> tuple[float, bool]:
    """The `along` semi-axis that holds `load` in an arc `across` wide, and whether it can.

    It is the shortest ellipse whose cage holds the load, no shorter than keeps
    neighbours D_Rmin apart; neighbours may not be farther than D_Rmax, which caps
    it. The flag is False when that cap leaves the load too little room.
    """
    span = sizing.span
    inset = sizing.robot_radius + sizing.safety_radius
    needed = load * math.pi * sizing.safety_radius**2 / PACKING
    inner_across = max(across - inset, 1e-6)
    along = needed / (0.5 * inner_across * (span + math.sin(2.0 * math.pi - span))) + inset
    key = round(across, 2)
    shortest = _along_for_spacing(n, key, sizing.d_rmin, span)
    longest = _along_for_spacing(n, key, sizing.d_rmax, span)
    along = max(along, shortest, across)
    return min(along, longest), along <= longest


@functools.lru_cache(maxsize=4096)
def _along_for_spacing(n: int, across: float, spacing: float, span: float) -> float:
    """`along` at which n robots on the elliptic arc are `spacing` apart (bisection;
    cached, as the controller asks for the same few shapes tick after tick)."""
    target = spacing * (n - 1)
    lo, hi = 0.0, max(target, across)
    if ellipse_arc_length(hi, across, span) < target:
        return hi
    for _ in range(24):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ellipse_arc_length(mid, across, span) < target else (lo, mid)
    return hi


@functools.lru_cache(maxsize=1024)
def across_for_spacing(n: int, along: float, spacing: float, span: float) -> float:
    """`across` at which n robots on an elliptic arc of semi-axis `along` are `spacing`
    apart (bisection; cached: a pushing blade asks for the same shapes tick after tick)."""
    target = spacing * (n - 1)
    lo, hi = 0.0, target
    for _ in range(24):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ellipse_arc_length(along, mid, span) < target else (lo, mid)
    return hi


@functools.lru_cache(maxsize=1024)
def narrowest_across(load: int, n: int, sizing: Sizing) -> float:
    """Smallest half-width (`across`) of a deformed arc that still holds `load`.

    The planner lets a flock that can deform through gaps this wide (plus its
    robots' radius and margin); the lower bound leaves one particle's width inside.
    """
    floor = sizing.robot_radius + 2.0 * sizing.safety_radius
    widest = radius_for_load(load, n, sizing)
    lo, hi = floor, max(widest, floor)
    if stretched_along(load, n, lo, sizing)[1]:
        return lo
    for _ in range(14):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if stretched_along(load, n, mid, sizing)[1] else (mid, hi)
    return hi


class ArcGeometry(FormationGeometry):
    """The planar flock: an arc, mouth forward, caging the polygon of its robots.

    It can deform through passages (Figure 5) and split into two sub-flocks.
    """

    dims = 2
    supports_deformation = True
    supports_split = True
    supports_pushing = True
    spacing_slack = SPACING_SLACK
    capacity_rule = staticmethod(capacity)
    radius_rule = staticmethod(arc_radius)
    load_rule = staticmethod(radius_for_load)

    def new_formation(self, centre, facing: np.ndarray, radius: float, members) -> Formation:
        heading = math.atan2(facing[1], facing[0])
        return Formation(centre, heading, radius, radius, self.span, members)

    def layout(self, flock: Formation, size: int) -> np.ndarray:
        """Slots at equal arc length on the (possibly deformed) arc."""
        return shape_slots(flock.centre, flock.heading, flock.along, flock.radius, size, flock.span)

    def cages(self, points: np.ndarray, robots: np.ndarray) -> np.ndarray:
        """Inside the polygon of the arc's robots."""
        return point_in_polygon(points, robots)

    def turn(self, flock: Formation, velocity: np.ndarray, max_angle: float) -> float:
        wanted = math.atan2(velocity[1], velocity[0])
        error = (wanted - flock.heading + math.pi) % (2 * math.pi) - math.pi
        turn = clamp(error, -max_angle, max_angle)
        flock.heading += turn
        return abs(turn)

    def neighbour_gaps(self, xy: np.ndarray) -> np.ndarray:
        """Along the arc, robot to robot in slot order."""
        gaps = np.empty(max(len(xy) - 1, 0))
        _successive_gaps(float_rows(xy), gaps)
        return gaps

    def spacing_within(self, xy: np.ndarray, low: float, high: float) -> bool:
        """The spacing rule in one compiled pass over the gaps, with no array of them
        (the metrics ask every control tick)."""
        return _successive_in_band(float_rows(xy), low, high)


@njit(cache=True)
def _successive_gaps(xy, gaps):
    """norms(xy[1:] - xy[:-1]) bit for bit (the same squares, summed in the same order)
    into `gaps`, compiled: the metrics' spacing rule reads it every tick."""
    for i in range(len(gaps)):
        gaps[i] = np.sqrt(squared_distance(xy[i + 1], xy[i]))


@njit(cache=True)
def _successive_in_band(xy, low, high):
    """gaps_in_band of _successive_gaps' gaps, each worked out as it is tested."""
    inside = True
    for i in range(len(xy) - 1):
        gap = np.sqrt(squared_distance(xy[i + 1], xy[i]))
        if np.isnan(gap):
            return True
        inside = inside and low <= gap <= high
    return inside

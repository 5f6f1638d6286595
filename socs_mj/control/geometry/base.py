"""What every formation geometry shares: packing, capacity, sizing and slot assignment.

A geometry (the planar arc, or the 3D net) answers the controller's shape questions:
how many particles n robots cage (C(n)), how wide the formation must open for a load,
where its slots lie, what it cages, how it turns. It also declares which flock
actions it supports, so the controller builds only those.
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.optimize import linear_sum_assignment

from socs_mj.config import Scenario, defaults
from socs_mj.control.state import Formation

PACKING = 0.6  # loose particles fill a cage between random loose and hexagonal packing
MIN_FLOCK = 3


def cage_count(region: float, particle_room: float) -> int:
    """Particles a cage region holds, each needing `particle_room` at PACKING density."""
    return int(PACKING * region / particle_room)


@dataclass(frozen=True)
class Sizing:
    """What bounds a formation's size: neighbours D_Rmin to D_Rmax apart, the room a robot
    and a particle (its safety radius) take, and the span of the arc or cap (rad)."""

    d_rmin: float
    d_rmax: float
    safety_radius: float
    robot_radius: float
    span: float


def within_spacing(radius: float, n: int, sizing: Sizing, radius_of: Callable) -> float:
    """`radius` kept between the radii at which neighbours are D_Rmin and D_Rmax apart."""
    span = sizing.span
    return min(max(radius, radius_of(n, sizing.d_rmin, span)), radius_of(n, sizing.d_rmax, span))


def smallest_flock(count: int, q_min: int, capacity_of: Callable[[int], int]) -> int:
    """The least n >= 3 whose `capacity_of(n)` reaches Q_min, capped at the robots available."""
    for n in range(MIN_FLOCK, count + 1):
        if capacity_of(n) >= q_min:
            return n
    return count


@njit(cache=True)
def gaps_in_band(gaps, low, high):
    """Whether no gap is below `low` or above `high`, as the numpy min and max tests it
    replaced (two reductions each tick) decide: any NaN makes both NaN, which passes."""
    inside = True
    for gap in gaps:
        if np.isnan(gap):
            return True
        inside = inside and low <= gap <= high
    return inside


def assign_slots(robots: np.ndarray, slots: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """`robots` in the order of the `slots` that cost them least travel to take."""
    _, order = linear_sum_assignment(
        np.linalg.norm(positions[:, None, :] - slots[None, :, :], axis=2)
    )
    return robots[np.argsort(order)]


class FormationGeometry(ABC):
    """The shape strategy of a flock: the arc in 2D, the spherical cap in 3D.

    A subclass names its pure sizing rules (its module's functions) and implements
    the shape methods; the sizing methods here apply the rules to the scenario.
    """

    dims: int
    supports_deformation: bool  # can lay itself on an ellipse through a passage
    supports_split: bool  # can split into two sub-flocks and merge again
    supports_pushing: bool  # its robots touch particles, so it can push those that lag
    spacing_slack: float  # m the widest formation's slots stay under D_Rmax
    capacity_rule: Callable  # (n, d_rmax, safety_radius, robot_radius, span) -> C(n)
    radius_rule: Callable  # (n, spacing, span) -> R(n, spacing)
    load_rule: Callable  # (load, n, sizing) -> R

    def __init__(self, scenario: Scenario):
        self.flock = scenario.flock
        self.robot_radius = scenario.robots.radius
        self.safety_radius = scenario.particles.safety_radius
        self.span = math.radians(scenario.flock.arc_span_deg)
        f = scenario.flock
        self.sizing = Sizing(f.d_rmin, f.d_rmax, self.safety_radius, self.robot_radius, self.span)
        # One geometry per episode and a few flock sizes and loads: cache per instance.
        self.capacity = functools.cache(self.capacity_of)
        self.load_radius = functools.cache(self._load_radius)
        self.radius_range = functools.cache(self._radius_range)
        self.nominal_radius = functools.cache(self._nominal_radius)

    # ------------------------------------------------------------ sizing
    def capacity_of(self, n: int) -> int:
        """C(n): particles n robots cage at their widest (`capacity` caches it)."""
        f = self.flock
        return self.capacity_rule(n, f.d_rmax, self.safety_radius, self.robot_radius, self.span)

    def spacing_radius(self, n: int, spacing: float) -> float:
        """Radius at which the formation's n robots stand `spacing` apart."""
        return self.radius_rule(n, spacing, self.span)

    def _load_radius(self, load: int, n: int) -> float:
        """Smallest radius whose cage holds `load`, within the spacing limits (asked
        every control tick: `load_radius` caches it)."""
        return self.load_rule(load, n, self.sizing)

    def _radius_range(self, n: int) -> tuple[float, float]:
        """Radii with neighbours D_Rmin apart and `spacing_slack` short of D_Rmax."""
        f = self.flock
        return self.spacing_radius(n, f.d_rmin), self.spacing_radius(
            n, f.d_rmax - self.spacing_slack
        )

    def _nominal_radius(self, n: int) -> float:
        """The radius halfway between the spacing limits: how a new formation starts."""
        f = self.flock
        return self.spacing_radius(n, 0.5 * (f.d_rmin + f.d_rmax))

    def leaving_depot(self, scenario: Scenario, n: int, parking: np.ndarray) -> Formation:
        """The first formation of n robots just outside the depot, its mouth toward the
        workspace's middle (level in 3D: the net starts at the depot's depth), the
        robots nearest each slot taking it."""
        members = np.arange(n)
        radius = self.nominal_radius(n)
        arena = np.asarray(scenario.arena.size, dtype=float)
        depot = np.asarray(scenario.depot.center, dtype=float)
        outward = arena / 2 - depot
        outward[2:] = 0.0
        unit = outward / np.linalg.norm(outward)
        half_extent = float(np.abs(unit) @ np.asarray(scenario.depot.size)) / 2
        margin = radius + 2 * self.robot_radius
        centre = np.clip(depot + (half_extent + margin) * unit, margin, arena - margin)
        flock = self.new_formation(centre, outward, radius, members)
        flock.members = assign_slots(members, self.layout(flock, n), parking[members])
        return flock

    def initial_size(self, count: int, q_min: int | None, particles: int) -> int:
        """n0 = min{n >= 3 : C(n) >= Q_min}, capped at the robots available; Q_min None
        is "auto" (config.defaults)."""
        if q_min is None:
            q_min = defaults.auto_q_min(self.capacity(count), particles)
        return smallest_flock(count, q_min, self.capacity)

    # ------------------------------------------------------------- shape
    @abstractmethod
    def new_formation(self, centre, facing: np.ndarray, radius: float, members) -> Formation:
        """An undeformed formation at `centre`, its mouth toward `facing`."""

    @abstractmethod
    def layout(self, flock: Formation, size: int) -> np.ndarray:
        """All `size` slot positions of the formation, gaps included."""

    def slots(self, flock: Formation) -> np.ndarray:
        """Where the formation's members should be: its layout without the gaps."""
        slots = self.layout(flock, flock.size)
        if flock.gaps:
            slots = np.delete(slots, list(flock.gaps), axis=0)
        return slots

    @abstractmethod
    def cages(self, points: np.ndarray, robots: np.ndarray) -> np.ndarray:
        """Which points the formation's robots (in slot order) enclose."""

    @abstractmethod
    def turn(self, flock: Formation, velocity: np.ndarray, max_angle: float) -> float:
        """Turn the heading toward the motion by at most `max_angle` rad; returns the
        angle turned."""

    @abstractmethod
    def neighbour_gaps(self, xy: np.ndarray) -> np.ndarray:
        """Distances between neighbouring robots of a formation, for the spacing rule."""

    def spacing_within(self, xy: np.ndarray, low: float, high: float) -> bool:
        """The spacing rule: every neighbour gap of the robots at `xy` in [low, high]
        (any NaN gap passes: see gaps_in_band)."""
        return gaps_in_band(self.neighbour_gaps(xy), low, high)

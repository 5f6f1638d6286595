"""Scenario files (tasks/*.toml) -> frozen, typed dataclasses.

The format is the contract in ``../shared/docs/scenario-format.md``. Everything a
file or an override can get wrong is refused here, before any simulation starts,
as a ScenarioError with the one line ``'<file>: <key>: <reason>'``. Keys are
written as in the file: ``name``, ``[flock] arc_span_deg``,
``[robots.sensors] rays``, ``[[obstacles]][2] z``; the entries of an array of
tables are numbered from 1 in file order.
"""

from __future__ import annotations

import copy
import difflib
import math
import operator
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NoReturn

import numpy as np

from socs_mj.core import geometry
from socs_mj.core.resources import tasks_dir

DEPOT_SPACING = 2.5
"""Depot grid spacing, in robot radii."""

_KEY_RE = re.compile(r"[A-Za-z0-9_-]+(\.[A-Za-z0-9_-]+)*")
_REQUIRED = object()
_LIMITS = {
    "gt": (operator.gt, ">"),
    "ge": (operator.ge, ">="),
    "lt": (operator.lt, "<"),
    "le": (operator.le, "<="),
}


class ScenarioError(ValueError):
    """One line: '<file>: <key>: <reason>'.

    The parts are kept as ``source``, ``key`` and ``reason``, and as ``args``, so
    the error survives pickling across worker processes.
    """

    def __init__(self, source: str, key: str, reason: str) -> None:
        reason = " ".join(str(reason).split())
        super().__init__(source, key, reason)
        self.source, self.key, self.reason = source, key, reason

    def __str__(self) -> str:
        return f"{self.source}: {self.key}: {self.reason}"


@dataclass(frozen=True)
class Arena:
    size: tuple[float, ...]


@dataclass(frozen=True)
class Sim:
    timestep: float = 0.01
    control_hz: float = 10.0
    supervisor_hz: float = 2.0

    @property
    def steps_per_control(self) -> int:
        """Physics steps per control tick (validated to be a whole number)."""
        return round(1.0 / (self.control_hz * self.timestep))


@dataclass(frozen=True)
class Sensors:
    obstacle_range: float = 3.0
    particle_range: float = 2.0
    rays: int = 16


@dataclass(frozen=True)
class Robots:
    count: int
    initial: int | None = None
    """None means "auto": computed from D_Rmin, D_Rmax and Q_min as the paper says."""
    radius: float = 0.15
    max_speed: float = 0.5
    mass: float = 2.0
    sensors: Sensors = field(default_factory=Sensors)


@dataclass(frozen=True)
class Depot:
    center: tuple[float, ...]
    size: tuple[float, ...]


@dataclass(frozen=True)
class Goal:
    center: tuple[float, ...]
    radius: float


@dataclass(frozen=True)
class Flock:
    d_rmin: float = 0.6
    d_rmax: float = 1.2
    arc_span_deg: float = 240.0
    cruise_speed: float = 0.25
    expansion: bool = True
    deformation: bool = True
    split: bool = True


@dataclass(frozen=True)
class Cluster:
    center: tuple[float, ...]
    count: int
    spread: float


@dataclass(frozen=True)
class Particles:
    radius: float = 0.06
    safety_radius: float = 0.15
    gain: float = 3.0
    mass: float = 0.05
    motion: str = "pso"
    flee_radius: float = 0.8
    max_speed: float = 0.3
    clusters: tuple[Cluster, ...] = ()
    points: tuple[tuple[float, ...], ...] = ()


@dataclass(frozen=True)
class Obstacle:
    polygon: tuple[tuple[float, float], ...]
    """Vertices, normalised to counter-clockwise order."""
    z: tuple[float, float] | None = None


@dataclass(frozen=True)
class Supervisor:
    kind: str = "fuzzy"
    alpha: float = 0.5
    t_min: float = 100.0
    t_max: float = 400.0
    q_min: int = 20
    d_ratio: tuple[float, float] = (0.5, 1.0)
    q_ratio: tuple[float, float] = (0.5, 1.0)


@dataclass(frozen=True)
class Scoring:
    penalty_per_s: float = 0.5


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    dims: int
    seed: int
    arena: Arena
    sim: Sim
    robots: Robots
    depot: Depot
    goal: Goal
    flock: Flock
    particles: Particles
    obstacles: tuple[Obstacle, ...]
    supervisor: Supervisor
    scoring: Scoring
    source: str
    """The file path as resolved; every error message starts with it."""
    text: str = field(repr=False)
    """The original file text, so logs can carry the exact scenario."""

    @property
    def particles_total(self) -> int:
        """Particles at t=0: every cluster's count plus the explicit points."""
        return sum(c.count for c in self.particles.clusters) + len(self.particles.points)


def _type_name(value: object) -> str:
    """TOML's name for a value's type, for 'must be X, not Y' messages."""
    names = {bool: "boolean", int: "integer", float: "float", str: "string", dict: "table"}
    if isinstance(value, list | tuple):
        return "array"
    return names.get(type(value), type(value).__name__)


def _is_number(value: object) -> bool:
    """Int or float, but not bool (TOML's true is no number)."""
    return isinstance(value, int | float) and not isinstance(value, bool)


def _is_vertex(value: object) -> bool:
    """An [x, y] pair of numbers."""
    return isinstance(value, list | tuple) and len(value) == 2 and all(map(_is_number, value))


def _fmt(values: Sequence[float]) -> str:
    """Coordinates for messages: (18, 1.5)."""
    return "(" + ", ".join(f"{v:g}" for v in values) + ")"


class _Table:
    """One TOML table being read: typed getters that name the key when they refuse."""

    def __init__(
        self, data: dict, source: str, header: str, prefix: str, overridden: frozenset[str]
    ) -> None:
        self.data, self.source, self.header, self.prefix = data, source, header, prefix
        self.overridden = overridden
        self.seen: set[str] = set()

    def label(self, key: str) -> str:
        """The key as the user sees it: 'name', '[flock] d_rmin' or '[flock]'."""
        return " ".join(part for part in (self.header, key) if part)

    def fail(self, key: str, reason: str) -> NoReturn:
        """Refuse, noting when the value came from an override rather than the file."""
        dotted = self.prefix + key
        if any(
            o == dotted or o.startswith(dotted + ".") or dotted.startswith(o + ".")
            for o in self.overridden
        ):
            reason += " (set by an override)"
        raise ScenarioError(self.source, self.label(key), reason)

    def _given(self, key: str, default: object) -> bool:
        """Mark the key as known; refuse it if required and absent; say whether it is set."""
        self.seen.add(key)
        if key in self.data:
            return True
        if default is _REQUIRED:
            self.fail(key, "missing required key")
        return False

    def value(self, key: str, default: object = _REQUIRED) -> object:
        """The raw value, or the default when absent."""
        return self.data[key] if self._given(key, default) else default

    def number(self, key: str, default: object = _REQUIRED, **limits: float) -> float:
        """A finite float (ints accepted) within the limits gt/ge/lt/le."""
        if not self._given(key, default):
            return default
        value = self.data[key]
        if not _is_number(value):
            self.fail(key, f"must be a number, not {_type_name(value)}")
        if not math.isfinite(value):
            self.fail(key, f"must be finite, got {value}")
        self._check_limits(key, value, limits)
        return float(value)

    def integer(self, key: str, default: object = _REQUIRED, **limits: float) -> int:
        """An integer (not bool, not float) within the limits gt/ge/lt/le."""
        if not self._given(key, default):
            return default
        value = self.data[key]
        if not isinstance(value, int) or isinstance(value, bool):
            self.fail(key, f"must be an integer, not {_type_name(value)}")
        self._check_limits(key, value, limits)
        return value

    def boolean(self, key: str, default: bool) -> bool:
        """true or false."""
        value = self.value(key, default)
        if not isinstance(value, bool):
            self.fail(key, f"must be true or false, not {_type_name(value)}")
        return value

    def string(self, key: str, default: object = _REQUIRED, choices: Sequence[str] = ()) -> str:
        """A string, one of the choices when they are given."""
        value = self.value(key, default)
        if not isinstance(value, str):
            self.fail(key, f"must be a string, not {_type_name(value)}")
        if choices and value not in choices:
            self.fail(key, f"must be one of {', '.join(map(repr, choices))}, got {value!r}")
        return value

    def vector(self, key: str, n: int, default: object = _REQUIRED, **limits: float):
        """An array of n finite numbers, each within the limits, as a tuple of floats."""
        if not self._given(key, default):
            return default
        value = self.data[key]
        if not isinstance(value, list | tuple) or len(value) != n:
            self.fail(key, f"must be an array of {n} numbers, got {value!r}")
        if not all(_is_number(v) and math.isfinite(v) for v in value):
            self.fail(key, f"must be an array of {n} finite numbers, got {value!r}")
        for v in value:
            self._check_limits(key, v, limits)
        return tuple(float(v) for v in value)

    def table(self, key: str) -> _Table:
        """A sub-table ([robots.sensors]); absent means every default."""
        value = self.value(key, {})
        if not isinstance(value, dict):
            self.fail(key, f"must be a table, not {_type_name(value)}")
        header = f"[{self.prefix}{key}]"
        return _Table(value, self.source, header, f"{self.prefix}{key}.", self.overridden)

    def tables(self, key: str) -> list[_Table]:
        """An array of tables ([[obstacles]]), entries labelled from 1."""
        value = self.value(key, [])
        if not isinstance(value, list | tuple) or not all(isinstance(v, dict) for v in value):
            self.fail(key, f"must be an array of tables ([[{self.prefix}{key}]]), got {value!r}")
        return [
            _Table(
                v,
                self.source,
                f"[[{self.prefix}{key}]][{k}]",
                f"{self.prefix}{key}.{k}.",
                self.overridden,
            )
            for k, v in enumerate(value, 1)
        ]

    def finish(self) -> None:
        """Refuse the first key no getter asked for, suggesting the nearest known one."""
        for key in self.data:
            if key not in self.seen:
                near = difflib.get_close_matches(key, sorted(self.seen), n=1)
                hint = f"; did you mean {near[0]!r}?" if near else ""
                self.fail(key, f"unknown key{hint}")

    def _check_limits(self, key: str, value: float, limits: Mapping[str, float]) -> None:
        for name, bound in limits.items():
            test, symbol = _LIMITS[name]
            if not test(value, bound):
                self.fail(key, f"must be {symbol} {bound:g}, got {value:g}")


def _arena(t: _Table, dims: int) -> Arena:
    """[arena]: one positive extent per dimension."""
    arena = Arena(size=t.vector("size", dims, gt=0))
    t.finish()
    return arena


def _sim(t: _Table) -> Sim:
    """[sim]: the control period must be a whole number of physics steps."""
    timestep = t.number("timestep", Sim.timestep, gt=0)
    control_hz = t.number("control_hz", Sim.control_hz, gt=0)
    steps = 1.0 / (control_hz * timestep)
    if round(steps) < 1 or abs(steps - round(steps)) > 1e-6:
        t.fail(
            "control_hz",
            f"1 / (control_hz * timestep) = {steps:.6g} must be a whole "
            "number (>= 1) of physics steps",
        )
    supervisor_hz = t.number("supervisor_hz", Sim.supervisor_hz, gt=0)
    if supervisor_hz > control_hz:
        t.fail(
            "supervisor_hz", f"must be <= [sim] control_hz ({control_hz:g}), got {supervisor_hz:g}"
        )
    t.finish()
    return Sim(timestep=timestep, control_hz=control_hz, supervisor_hz=supervisor_hz)


def _sensors(t: _Table) -> Sensors:
    """[robots.sensors]: particles are sensed closer than obstacles (R_part < R_obs)."""
    obstacle_range = t.number("obstacle_range", Sensors.obstacle_range, gt=0)
    particle_range = t.number("particle_range", Sensors.particle_range, gt=0)
    if particle_range >= obstacle_range:
        t.fail(
            "particle_range",
            f"must be < [robots.sensors] obstacle_range "
            f"({obstacle_range:g}), got {particle_range:g}",
        )
    rays = t.integer("rays", Sensors.rays, ge=3)
    t.finish()
    return Sensors(obstacle_range=obstacle_range, particle_range=particle_range, rays=rays)


def _robots(t: _Table) -> Robots:
    """[robots]: `initial` is an integer in 1..count or "auto" (None)."""
    count = t.integer("count", ge=1)
    initial = t.value("initial", "auto")
    if initial == "auto":
        initial = None
    elif not isinstance(initial, int) or isinstance(initial, bool):
        t.fail("initial", f'must be an integer or "auto", not {_type_name(initial)}')
    elif initial < 1:
        t.fail("initial", f"must be >= 1, got {initial}")
    elif initial > count:
        t.fail("initial", f"more initial robots ({initial}) than [robots] count ({count})")
    robots = Robots(
        count=count,
        initial=initial,
        radius=t.number("radius", Robots.radius, gt=0),
        max_speed=t.number("max_speed", Robots.max_speed, gt=0),
        mass=t.number("mass", Robots.mass, gt=0),
        sensors=_sensors(t.table("sensors")),
    )
    t.finish()
    return robots


def _polygon(t: _Table, arena: Arena) -> tuple[tuple[float, float], ...]:
    """[[obstacles]] polygon: a simple polygon with every vertex inside the arena."""
    raw = t.value("polygon")
    if not isinstance(raw, list | tuple) or not all(map(_is_vertex, raw)):
        t.fail("polygon", f"must be an array of [x, y] vertices, got {raw!r}")
    if len(raw) < 3:
        t.fail("polygon", f"needs at least 3 vertices, got {len(raw)}")
    poly = np.array(raw, dtype=float)
    if not np.isfinite(poly).all():
        t.fail("polygon", "vertices must be finite")
    width, height = arena.size[:2]
    for k, (x, y) in enumerate(poly, 1):
        if not (0 <= x <= width and 0 <= y <= height):
            t.fail(
                "polygon",
                f"vertex {k} {_fmt((x, y))} lies outside the arena "
                f"[0, {width:g}] x [0, {height:g}]",
            )
    if len(np.unique(poly, axis=0)) < len(poly):
        t.fail("polygon", "has a repeated vertex")
    if np.linalg.matrix_rank(poly - poly.mean(axis=0)) < 2:
        t.fail("polygon", "has zero area (all vertices on one line)")
    if not geometry.is_simple(poly):
        t.fail("polygon", "is self-intersecting")
    return tuple((float(x), float(y)) for x, y in geometry.ensure_ccw(poly))


def _obstacle(t: _Table, dims: int, arena: Arena) -> Obstacle:
    """[[obstacles]]: a polygon, plus the prism's z = [z0, z1] in 3D (and only in 3D)."""
    polygon = _polygon(t, arena)
    z = None
    if dims == 2 and "z" in t.data:
        t.fail("z", "only for dims = 3")
    if dims == 3:
        z = t.vector("z", 2, ge=0, le=arena.size[2])
        if z[0] >= z[1]:
            t.fail("z", f"must be [z0, z1] with z0 < z1, got [{z[0]:g}, {z[1]:g}]")
    t.finish()
    return Obstacle(polygon=polygon, z=z)


def _z_overlaps(obstacle: Obstacle, lo: float, hi: float) -> bool:
    """Whether the z interval [lo, hi] meets the obstacle's prism (always, in 2D)."""
    return obstacle.z is None or (lo < obstacle.z[1] and obstacle.z[0] < hi)


def inside_arena(points: np.ndarray, arena: Arena, margin: float = 0.0) -> np.ndarray:
    """Points (M, dims) at least `margin` inside every wall."""
    size = np.asarray(arena.size)
    return np.all((points >= margin) & (points <= size - margin), axis=1)


def hits_obstacle(points: np.ndarray, obstacle: Obstacle, margin: float) -> np.ndarray:
    """Points (M, dims) inside the obstacle or closer than `margin` to it (z extent in 3D)."""
    near = geometry.signed_distance_to_polygon(points[:, :2], obstacle.polygon) < margin
    if obstacle.z is not None:
        z = points[:, 2]
        near &= (z > obstacle.z[0] - margin) & (z < obstacle.z[1] + margin)
    return near


def depot_grid(depot: Depot, radius: float) -> np.ndarray:
    """Every robot slot of the depot: a centred xy grid, spacing DEPOT_SPACING * radius."""
    spacing = DEPOT_SPACING * radius
    axes = []
    for c, s in zip(depot.center[:2], depot.size[:2], strict=True):
        n = math.floor((s - 2 * radius) / spacing + 1e-9) + 1 if s >= 2 * radius else 0
        axes.append(c + spacing * (np.arange(n) - (n - 1) / 2))
    xs, ys = np.meshgrid(*axes, indexing="xy")
    slots = np.column_stack([xs.ravel(), ys.ravel()])
    if len(depot.center) == 3:
        slots = np.column_stack([slots, np.full(len(slots), depot.center[2])])
    return slots


def _depot(t: _Table, dims: int, arena: Arena, robots: Robots, obstacles) -> Depot:
    """[depot]: inside the arena, clear of obstacles, with a grid slot for every robot."""
    depot = Depot(center=t.vector("center", dims), size=t.vector("size", dims, gt=0))
    lo = np.subtract(depot.center, np.divide(depot.size, 2))
    hi = np.add(depot.center, np.divide(depot.size, 2))
    if (lo < 0).any() or (hi > np.asarray(arena.size)).any():
        t.fail(
            "center", f"depot {_fmt(lo)} to {_fmt(hi)} extends outside the arena {_fmt(arena.size)}"
        )
    rect = [(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])]
    for k, obstacle in enumerate(obstacles, 1):
        z_lo, z_hi = (lo[2], hi[2]) if dims == 3 else (0.0, 0.0)
        if geometry.polygons_overlap(rect, obstacle.polygon) and _z_overlaps(obstacle, z_lo, z_hi):
            t.fail("center", f"depot overlaps [[obstacles]][{k}]")
    capacity = len(depot_grid(depot, robots.radius))
    if capacity < robots.count:
        t.fail(
            "size",
            f"holds only {capacity} robots in a grid with spacing "
            f"{DEPOT_SPACING:g} * radius = {DEPOT_SPACING * robots.radius:g} m, "
            f"but [robots] count is {robots.count}",
        )
    t.finish()
    return depot


def _goal(t: _Table, dims: int, arena: Arena, obstacles) -> Goal:
    """[goal]: a disc (ball in 3D) inside the arena that no obstacle touches."""
    goal = Goal(center=t.vector("center", dims), radius=t.number("radius", gt=0))
    half_side = min(arena.size[:2]) / 2
    if goal.radius >= half_side:
        t.fail(
            "radius", f"must be < half the smaller arena side ({half_side:g}), got {goal.radius:g}"
        )
    center = np.asarray(goal.center)
    if not inside_arena(center[None], arena)[0]:
        t.fail("center", f"{_fmt(center)} lies outside the arena {_fmt(arena.size)}")
    z = center[2] if dims == 3 else 0.0
    for k, obstacle in enumerate(obstacles, 1):
        if not _z_overlaps(obstacle, z - goal.radius, z + goal.radius):
            continue
        if geometry.point_in_polygon(center[:2], obstacle.polygon):
            t.fail("center", f"{_fmt(center)} lies inside [[obstacles]][{k}]")
        dist = float(geometry.distance_to_polygon(center[:2], obstacle.polygon))
        if dist < goal.radius:
            t.fail(
                "center",
                f"goal (radius {goal.radius:g}) overlaps [[obstacles]][{k}], "
                f"which is {dist:.3g} m from its centre",
            )
    t.finish()
    return goal


def _flock(t: _Table, robots: Robots) -> Flock:
    """[flock]: neighbour spacing wide enough for two robots, a feasible cruise speed."""
    d_rmin = t.number("d_rmin", Flock.d_rmin, gt=0)
    if d_rmin <= 2 * robots.radius:
        t.fail(
            "d_rmin",
            f"must be > 2 * [robots] radius = {2 * robots.radius:g} or "
            f"neighbouring robots collide, got {d_rmin:g}",
        )
    d_rmax = t.number("d_rmax", Flock.d_rmax, gt=0)
    if d_rmax <= d_rmin:
        t.fail("d_rmax", f"must be > [flock] d_rmin ({d_rmin:g}), got {d_rmax:g}")
    arc_span_deg = t.number("arc_span_deg", Flock.arc_span_deg, ge=180, le=270)
    cruise_speed = t.number("cruise_speed", Flock.cruise_speed, gt=0)
    if cruise_speed > robots.max_speed:
        t.fail(
            "cruise_speed",
            f"must be <= [robots] max_speed ({robots.max_speed:g}), got {cruise_speed:g}",
        )
    flock = Flock(
        d_rmin=d_rmin,
        d_rmax=d_rmax,
        arc_span_deg=arc_span_deg,
        cruise_speed=cruise_speed,
        expansion=t.boolean("expansion", Flock.expansion),
        deformation=t.boolean("deformation", Flock.deformation),
        split=t.boolean("split", Flock.split),
    )
    t.finish()
    return flock


def _cluster(t: _Table, dims: int, arena: Arena) -> Cluster:
    """[[particles.clusters]]: a Gaussian cluster centred inside the arena."""
    cluster = Cluster(
        center=t.vector("center", dims),
        count=t.integer("count", ge=1),
        spread=t.number("spread", gt=0),
    )
    if not inside_arena(np.asarray(cluster.center)[None], arena)[0]:
        t.fail("center", f"{_fmt(cluster.center)} lies outside the arena {_fmt(arena.size)}")
    t.finish()
    return cluster


def _point(t: _Table, dims: int, arena: Arena, obstacles, radius: float) -> tuple[float, ...]:
    """[[particles.points]] position: free space, by the same test samples must pass."""
    position = t.vector("position", dims)
    p = np.asarray(position)[None]
    if not inside_arena(p, arena, radius)[0]:
        t.fail(
            "position",
            f"{_fmt(position)} lies outside the arena {_fmt(arena.size)} "
            f"(or within the particle radius {radius:g} of a wall)",
        )
    for k, obstacle in enumerate(obstacles, 1):
        if hits_obstacle(p, obstacle, radius)[0]:
            t.fail(
                "position",
                f"{_fmt(position)} lies inside [[obstacles]][{k}] "
                f"or within the particle radius {radius:g} of it",
            )
    t.finish()
    return position


def _particles(t: _Table, dims: int, arena: Arena, obstacles) -> Particles:
    """[particles]: the safety radius S_p cannot be smaller than the particle itself."""
    radius = t.number("radius", Particles.radius, gt=0)
    safety_radius = t.number("safety_radius", Particles.safety_radius, gt=0)
    if safety_radius < radius:
        t.fail(
            "safety_radius", f"must be >= [particles] radius ({radius:g}), got {safety_radius:g}"
        )
    particles = Particles(
        radius=radius,
        safety_radius=safety_radius,
        gain=t.number("gain", Particles.gain, ge=0),
        mass=t.number("mass", Particles.mass, gt=0),
        motion=t.string("motion", Particles.motion, choices=("static", "pso")),
        flee_radius=t.number("flee_radius", Particles.flee_radius, gt=0),
        max_speed=t.number("max_speed", Particles.max_speed, gt=0),
        clusters=tuple(_cluster(c, dims, arena) for c in t.tables("clusters")),
        points=tuple(_point(p, dims, arena, obstacles, radius) for p in t.tables("points")),
    )
    t.finish()
    return particles


def _ratio(t: _Table, key: str, default: tuple[float, float]) -> tuple[float, float]:
    """A membership pair [a, b] with 0 <= a < b."""
    a, b = t.vector(key, 2, default, ge=0)
    if a >= b:
        t.fail(key, f"must be [a, b] with a < b, got [{a:g}, {b:g}]")
    return a, b


def _supervisor(t: _Table) -> Supervisor:
    """[supervisor]: T_min <= T_max and the fuzzy parameters in range."""
    kind = t.string("kind", Supervisor.kind, choices=("fuzzy", "rules", "crisp"))
    alpha = t.number("alpha", Supervisor.alpha, ge=0, le=1)
    t_min = t.number("t_min", Supervisor.t_min, ge=0)
    t_max = t.number("t_max", Supervisor.t_max, gt=0)
    if t_min > t_max:
        t.fail("t_min", f"must be <= [supervisor] t_max ({t_max:g}), got {t_min:g}")
    supervisor = Supervisor(
        kind=kind,
        alpha=alpha,
        t_min=t_min,
        t_max=t_max,
        q_min=t.integer("q_min", Supervisor.q_min, ge=0),
        d_ratio=_ratio(t, "d_ratio", Supervisor.d_ratio),
        q_ratio=_ratio(t, "q_ratio", Supervisor.q_ratio),
    )
    t.finish()
    return supervisor


def _scoring(t: _Table) -> Scoring:
    """[scoring]: the late penalty cannot reward lateness."""
    scoring = Scoring(penalty_per_s=t.number("penalty_per_s", Scoring.penalty_per_s, ge=0))
    t.finish()
    return scoring


def _build(raw: dict, source: str, text: str, overridden: frozenset[str]) -> Scenario:
    """Validate the raw TOML dict section by section; later sections see earlier ones."""
    top = _Table(raw, source, "", "", overridden)
    name = top.string("name")
    if not name.strip():
        top.fail("name", "must not be empty")
    description = top.string("description", "")
    dims = top.integer("dims", 2)
    if dims not in (2, 3):
        top.fail("dims", f"must be 2 or 3, got {dims}")
    seed = top.integer("seed", 0, ge=0)
    arena = _arena(top.table("arena"), dims)
    sim = _sim(top.table("sim"))
    robots = _robots(top.table("robots"))
    obstacles = tuple(_obstacle(t, dims, arena) for t in top.tables("obstacles"))
    scenario = Scenario(
        name=name,
        description=description,
        dims=dims,
        seed=seed,
        arena=arena,
        sim=sim,
        robots=robots,
        depot=_depot(top.table("depot"), dims, arena, robots, obstacles),
        goal=_goal(top.table("goal"), dims, arena, obstacles),
        flock=_flock(top.table("flock"), robots),
        particles=_particles(top.table("particles"), dims, arena, obstacles),
        obstacles=obstacles,
        supervisor=_supervisor(top.table("supervisor")),
        scoring=_scoring(top.table("scoring")),
        source=source,
        text=text,
    )
    top.finish()
    return scenario


def _split_key(key: object, source: str) -> list[str]:
    """A dotted override key ('flock.split') as its parts; anything else is refused."""
    if not isinstance(key, str) or not _KEY_RE.fullmatch(key):
        raise ScenarioError(
            source, str(key), "override key must be dotted bare keys, e.g. flock.split"
        )
    return key.split(".")


def parse_override(text: str) -> tuple[str, object]:
    """'flock.split=false' -> ('flock.split', False).

    The value is read as a TOML value (numbers, booleans, arrays, quoted and
    inline tables); anything that is not valid TOML is taken as a bare string, so
    'supervisor.kind=rules' works unquoted.
    """
    key, sep, value = (part.strip() for part in text.partition("="))
    if not sep or not _KEY_RE.fullmatch(key):
        raise ScenarioError("override", text, "expected key=value, e.g. flock.split=false")
    if not value or "\n" in value:
        raise ScenarioError("override", key, "expected one-line value after '='")
    try:
        return key, tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        return key, value


def apply_overrides(
    raw: dict, overrides: Mapping[str, object] | None, source: str = "override"
) -> dict:
    """A copy of raw with each dotted key set, creating tables on the way.

    Applied before validation, so an override is checked exactly like the same
    key in the file, unknown keys included. Arrays of tables are replaced whole
    (e.g. ``particles.clusters=[]``), never indexed into.
    """
    out = copy.deepcopy(raw)
    for key, value in (overrides or {}).items():
        parts = _split_key(key, source)
        table = out
        for depth, part in enumerate(parts[:-1], 1):
            table = table.setdefault(part, {})
            if not isinstance(table, dict):
                where = ".".join(parts[:depth])
                raise ScenarioError(source, key, f"cannot override inside {where}: not a table")
        table[parts[-1]] = value
    return out


def parse_scenario(
    text: str, source: str = "<string>", overrides: Mapping[str, object] | None = None
) -> Scenario:
    """A scenario from TOML text, e.g. the copy a log carries; `source` names it in errors."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(source, "syntax", f"invalid TOML: {err}") from None
    raw = apply_overrides(raw, overrides, source)
    return _build(raw, source, text, frozenset(overrides or ()))


def scenario_names() -> list[str]:
    """The bundled scenarios (stems of tasks/*.toml), sorted."""
    return sorted(p.stem for p in tasks_dir().glob("*.toml"))


def resolve_scenario(name_or_path: str | Path) -> Path:
    """An existing file path as given, else the bundled scenario of that name."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    bundled = tasks_dir() / f"{name_or_path}.toml"
    if isinstance(name_or_path, str) and _KEY_RE.fullmatch(name_or_path) and bundled.is_file():
        return bundled
    if isinstance(name_or_path, Path) or path.suffix or len(path.parts) > 1:
        raise ScenarioError(str(path), "file", "no such file")
    names = ", ".join(scenario_names()) or "none"
    raise ScenarioError(
        str(name_or_path),
        "scenario",
        f"unknown scenario (bundled: {names}); or give a path to a .toml file",
    )


def load_scenario(
    name_or_path: str | Path, overrides: Mapping[str, object] | None = None
) -> Scenario:
    """Read, override and validate a scenario file or bundled name."""
    path = resolve_scenario(name_or_path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ScenarioError(str(path), "file", "not UTF-8 text") from None
    except OSError as err:
        raise ScenarioError(str(path), "file", f"cannot read: {err.strerror or err}") from None
    return parse_scenario(text, str(path), overrides)


def free_points(points: np.ndarray, scenario: Scenario) -> np.ndarray:
    """Points (M, dims) a particle may start at: off the walls and clear of every obstacle."""
    radius = scenario.particles.radius
    ok = inside_arena(points, scenario.arena, radius)
    for obstacle in scenario.obstacles:
        ok &= ~hits_obstacle(points, obstacle, radius)
    return ok

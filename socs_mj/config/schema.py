"""The scenario schema: frozen dataclasses with their defaults, and ScenarioError,
the one-line refusal every check raises."""

from __future__ import annotations

from dataclasses import dataclass, field

from socs_mj.core.text import MAX_ECHO, shown

DEPOT_SPACING = 2.5
"""Depot grid spacing, in robot radii."""


class ScenarioError(ValueError):
    """One line: '<file>: <key>: <reason>', each part printable and cut short.

    The parts are kept as ``source``, ``key`` and ``reason``, and as ``args``, so
    the error survives pickling across worker processes.
    """

    def __init__(self, source: str, key: str, reason: str) -> None:
        source, key = shown(str(source), 2 * MAX_ECHO), shown(str(key))
        reason = shown(" ".join(str(reason).split()), 4 * MAX_ECHO)
        super().__init__(source, key, reason)
        self.source, self.key, self.reason = source, key, reason

    def __str__(self) -> str:
        return f"{self.source}: {self.key}: {self.reason}"


@dataclass(frozen=True)
class Arena:
    size: tuple[float, ...]


@dataclass(frozen=True)
class Sim:
    timestep: float = 0.01  # what socs_mj.config.defaults.timestep gives at 5 Hz
    control_hz: float = 5.0
    supervisor_hz: float = 1.0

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
    d_rmin: float = 0.4  # derived from the robots when a file leaves it out
    d_rmax: float = 0.9  # ... and from the particles (config.defaults)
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
    alpha: float = 0.3
    t_min: float = 169.0  # derived from the arena when a file leaves it out (config.defaults)
    t_max: float = 400.0
    q_min: int | None = None
    """None means "auto": derived from C(N) and the particles (config.defaults)."""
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

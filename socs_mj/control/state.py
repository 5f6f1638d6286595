"""What the flock agrees on: its formations and the flock-wide record of one run.

The flock is anonymous and leaderless: the formations' virtual centres, headings and
shapes are what the robots agree on by communication, and every robot runs the same
rule on them. `FlockState` is also what observations, metrics and logs read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from socs_mj.control.supervisor import Behaviour


@dataclass
class WallSweep:
    """A cluster goal's sweep against the wall it is pressed to (control.walls)."""

    normal: np.ndarray  # unit vector out of the wall at the cluster, toward the flock
    started: float  # s
    phase: str = "close"  # "close" (in, mouth first), "back" (off, mouth kept), "done"
    stop: np.ndarray | None = None  # where the centre stopped closing in


@dataclass
class TemporaryGoal:
    """Where the flock heads while exploring: a cluster of sensed particles, or a random
    unexplored cell (control.exploration chooses them)."""

    position: np.ndarray
    kind: str  # "cluster" or "random"
    members: np.ndarray  # particle ids of the cluster (empty for random goals)
    chosen_at: float
    count: int
    sweep: WallSweep | None = None  # a cluster's sweep against its wall, once started
    # Where it was when chosen: `position` follows the cluster's particles.
    origin: np.ndarray = field(init=False)

    def __post_init__(self):
        self.origin = np.array(self.position, dtype=float)


@dataclass(frozen=True)
class Passage:
    """The narrowest stretch of the way ahead of a formation (control.deformation)."""

    half_width: float  # m of half-width it leaves the arc's centre
    middle: np.ndarray  # a point on its midline, where narrowest
    normal: np.ndarray  # unit vector across it


@dataclass
class Formation:
    """One arc (or net) of robots and what it cages: the flock, or one of two sub-flocks.

    The arc lies on an ellipse with semi-axis `along` on the heading and `radius`
    across it; undeformed, the two are equal and the arc is circular. A net keeps
    its 3D heading in `forward` (and its yaw in `heading`).
    """

    centre: np.ndarray
    heading: float
    radius: float  # half-width across the heading: R_F when undeformed
    along: float  # semi-axis on the heading
    span: float
    members: np.ndarray  # robot indices in slot order (gaps left out)
    gaps: tuple[int, ...] = ()  # slot indices kept free for arriving recruits
    temporary_goal: TemporaryGoal | None = None
    caged: np.ndarray | None = None  # bool per particle id, inside this formation
    collected: int = 0
    waypoint: np.ndarray | None = None
    slots: np.ndarray | None = None  # where its members should be now
    merging: bool = False  # a sub-flock heading for the merge point
    settled: bool = True  # False from a split or merge until its robots reach their slots
    critical_distance: float = 0.0  # the flock's D_C, for the explorer
    forward: np.ndarray | None = None  # 3D heading (unit vector); None in the plane
    passage: Passage | None = None  # the narrow way ahead, where deformation measures one

    @property
    def size(self) -> int:
        """Robots the formation is laid out for, recruits still on their way included."""
        return len(self.members) + len(self.gaps)

    @property
    def deformed(self) -> bool:
        return self.along > self.radius + 1e-6

    def heading_cosine(self, direction: np.ndarray) -> float:
        """Cosine of the angle between the heading and the planar unit `direction`."""
        x, y = direction.tolist()
        return math.cos(self.heading) * x + math.sin(self.heading) * y

    def slot_order(self) -> np.ndarray:
        """Robot per slot index, -1 in the gaps."""
        order = np.full(self.size, -1)
        taken = [i for i in range(self.size) if i not in self.gaps]
        order[taken] = self.members
        return order


@dataclass(frozen=True)
class FlockOutcome:
    """What a run's summary reports of the flock's own decisions (a log rebuilds it)."""

    temporary_goal_origins: tuple[np.ndarray, ...]  # where each goal was when chosen
    caged: int  # Q at the end
    exploit_time: float | None
    exploit_reason: str


@dataclass
class FlockState:
    """The flock-wide record: supervision, the cage, and its formations.

    `centre`, `heading`, `radius`, `along`, `span`, `forward` and `temporary_goal` are
    those of the first formation; `members`, `caged` and `collected` cover all of them.
    """

    formations: list[Formation]
    behaviour: Behaviour = Behaviour.EXPLORATION
    formed: bool = False
    temporary_goals: list[TemporaryGoal] = field(default_factory=list)
    collected: int = 0
    caged: np.ndarray | None = None  # bool per particle id (sensed inside a formation)
    distance_to_goal: float = 0.0
    critical_distance: float = 0.0
    fd: float = 1.0
    capacity: int = 0
    exploit_time: float | None = None
    exploit_reason: str = ""
    recruits: list[int] = field(default_factory=list)  # robots on their way to join

    @property
    def first(self) -> Formation:
        return self.formations[0]

    @property
    def centre(self) -> np.ndarray:
        return self.first.centre

    @property
    def heading(self) -> float:
        return self.first.heading

    @property
    def forward(self) -> np.ndarray | None:
        return self.first.forward

    @property
    def radius(self) -> float:
        return self.first.radius

    @property
    def along(self) -> float:
        return self.first.along

    @property
    def span(self) -> float:
        """Current span (rad): the configured one, opened while delivering."""
        return self.first.span

    @property
    def temporary_goal(self) -> TemporaryGoal | None:
        return self.first.temporary_goal

    @property
    def members(self) -> np.ndarray:
        """Robot indices in slot order, formation after formation (a single formation's
        own array, read several times a tick: not to be written to)."""
        if len(self.formations) == 1:
            return self.formations[0].members
        return np.concatenate([f.members for f in self.formations])

    @property
    def slots(self) -> np.ndarray:
        """Where the members should be, formation after formation (a single formation's
        own array, as for `members`)."""
        if len(self.formations) == 1:
            return self.formations[0].slots
        return np.concatenate([f.slots for f in self.formations])

    def parked(self, robots: int) -> list[int]:
        """Robots in the depot (of `robots` in all): neither in a formation nor on their
        way to one."""
        busy = set(self.members.tolist()) | set(self.recruits)
        return [i for i in range(robots) if i not in busy]

    @property
    def groups(self) -> list[np.ndarray]:
        """Each formation's robots in slot order."""
        return [f.members for f in self.formations]

    @property
    def exploring(self) -> bool:
        return self.behaviour == Behaviour.EXPLORATION

    @property
    def transition(self) -> bool:
        """Forming, expanding, splitting or merging: spacing rules are suspended."""
        formations = self.formations
        if not self.formed or self.recruits or len(formations) > 1:
            return True
        return bool(formations) and not formations[0].settled  # all() of one, every tick

    def flock_size(self) -> int:
        """Robots of the whole flock, those on their way to join included."""
        return sum(f.size for f in self.formations)

    def outcome(self) -> FlockOutcome:
        return FlockOutcome(
            tuple(goal.origin for goal in self.temporary_goals),
            self.collected,
            self.exploit_time,
            self.exploit_reason,
        )

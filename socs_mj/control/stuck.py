"""Stuck detection: a flock that makes no progress toward its target notices, and gets out.

Progress is measured at the supervisor's rate on the first formation: its centre's
straight distance to the target it plans for. When that has not shrunk by
PROGRESS_M within STUCK_S, and the centre itself has not moved PROGRESS_M either, the
flock is stuck (a small obstacle inside or astride the arc, a pocket the potential
field holds it in). It then, while exploring, drops its temporary goal and keeps
away from that goal's area for AVOID_S (control.exploration's `avoid`); in
Exploitation, where the goal cannot be dropped, it squeezes to its tightest circle
for SQUEEZE_S so the planner's narrowest way fits it. Stuck there again, not having
got away (squeezing did not get it through), it also keeps its centre out of that
spot for AVOID_S, so the planner routes round it (or, with no way round, waits by it
until then): generated `large-0` squeezed 23 times at one gap, and finished 77 s short
of the hard cap. Each time it logs a `stuck` event, and `recovered` once it moves on
again.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from socs_mj.control.exploration import Explorer
from socs_mj.control.state import FlockState
from socs_mj.core.events import EventLog
from socs_mj.core.vec import length

STUCK_S = 30.0  # s without progress after which the flock counts as stuck
PROGRESS_M = 1.0  # m of progress toward the target (or of motion) that counts
AVOID_S = 120.0  # s a goal area the flock was stuck at is kept away from
SQUEEZE_S = 20.0  # s a stuck exploiting flock keeps to its tightest circle


class StuckWatch:
    """Watches the first formation's progress toward its target."""

    def __init__(self, events: EventLog):
        self.events = events
        self.samples: deque = deque()  # (time, centre, distance to the target)
        self.target: np.ndarray | None = None
        self.stuck_at: np.ndarray | None = None  # where the flock last got stuck
        self.squeeze_until = -np.inf
        self.again = False  # the last stuck came before it had got away from the one before
        self.traps: list = []  # ((centre, radius), until): spots kept out of (Planner.traps)

    def check(self, time_s: float, centre: np.ndarray, target: np.ndarray | None) -> bool:
        """True when the flock has just been found stuck (the caller recovers)."""
        if target is None or self.target is None or not _close(target, self.target):
            self.target = None if target is None else np.array(target, dtype=float)
            self.samples.clear()
        if target is None:
            return False
        distance = length(target - centre)
        self.samples.append((time_s, np.array(centre, dtype=float), distance))
        self._recovered(time_s, centre)
        while self.samples and time_s - self.samples[0][0] > STUCK_S:
            self.samples.popleft()
        start_time, start_centre, start_distance = self.samples[0]
        if time_s - start_time < STUCK_S - 1e-6:
            return False
        moved = length(centre - start_centre)
        if start_distance - distance >= PROGRESS_M or moved >= PROGRESS_M:
            return False
        self.samples.clear()
        self.again = self.stuck_at is not None
        self.stuck_at = np.array(centre, dtype=float)
        return True

    def watch(self, time_s: float, state: FlockState, target, explorer: Explorer) -> bool:
        """Whether the flock was just found stuck; it then drops its temporary goal and
        keeps away from it, or (exploiting) squeezes to its tightest circle. Only a
        single, formed formation is watched (sub-flocks wait for each other)."""
        flock = state.first
        single = len(state.formations) == 1 and state.formed
        self._lift_traps(time_s, explorer.planner)
        if not self.check(time_s, flock.centre, target if single else None):
            return False
        goal = flock.temporary_goal
        if state.exploring and goal is not None:
            explorer.avoid(goal, time_s + AVOID_S)
            flock.temporary_goal = None
            self.report(time_s, flock.centre, "left its goal")
            return True
        self.squeeze_until = time_s + SQUEEZE_S
        if self.again:
            spot = (tuple(round(v, 1) for v in flock.centre.tolist()), round(flock.radius, 1))
            self.traps.append((spot, time_s + AVOID_S))
            self._lift_traps(time_s, explorer.planner)
        self.report(time_s, flock.centre, "kept out" if self.again else "squeezed")
        return True

    def _lift_traps(self, time_s: float, planner) -> None:
        """The planner's traps: the spots still kept out of."""
        self.traps = [(spot, until) for spot, until in self.traps if until > time_s]
        traps = tuple(spot for spot, _ in self.traps)
        if traps != planner.traps:
            planner.traps = traps

    def report(self, time_s: float, centre: np.ndarray, action: str) -> None:
        self.events.emit(time_s, "stuck", x=float(centre[0]), y=float(centre[1]), action=action)

    def squeezing(self, time_s: float) -> bool:
        return time_s < self.squeeze_until

    def _recovered(self, time_s: float, centre: np.ndarray) -> None:
        """Once the flock is PROGRESS_M away from where it got stuck, it has recovered."""
        if self.stuck_at is not None and length(centre - self.stuck_at) >= PROGRESS_M:
            self.events.emit(time_s, "recovered", x=float(centre[0]), y=float(centre[1]))
            self.stuck_at = None


def _close(a: np.ndarray, b: np.ndarray) -> bool:
    """np.allclose(a, b) for finite points, on plain floats: numpy's calls on two
    coordinates cost most of a supervisor tick's watch."""
    return all(
        abs(x - y) <= 1e-8 + 1e-5 * abs(y) for x, y in zip(a.tolist(), b.tolist(), strict=True)
    )

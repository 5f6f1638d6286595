"""The hooks of `supervisor` mode: where an outside policy's decision enters the model.

Only the explore/exploit decision and the choice of temporary goal come from outside;
formations, actions and potential fields stay the built-in model's. The controller
decides between the two halves of its tick (FlockController.sense, .command), so the
policy sees exactly the inputs the built-in supervisor would decide from.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from socs_mj.control.exploration import Explorer, ExplorerView
from socs_mj.control.state import FlockState, TemporaryGoal
from socs_mj.control.supervisor import Behaviour, Decision, Supervisor, SupervisorInput

CANDIDATES = 4
"""K: the explorer's best open clusters offered to the policy as temporary goals."""
CANDIDATE_FEATURES = ("dx", "dy", "dz", "count", "travel_m", "value")
"""Per candidate: its offset from the flock's centre (dz 0 in the plane), its particles,
the travel to it around known obstacles, and the explorer's value for it."""


class PolicySupervisor:
    """Stands in for the built-in supervisor and returns the policy's behaviour.

    The built-in supervisor still grades every input, so FD and its memberships are
    logged as in `auto`; it is reset before each decision so that its own latch never
    overrules the policy (the controller latches Exploitation itself). The reason of a
    decision is the built-in supervisor's when the two agree, else "policy".
    """

    def __init__(self, inner: Supervisor):
        self.inner = inner
        self.exploit = False  # the policy's latest decision

    def reset(self) -> None:
        self.inner.reset()
        self.exploit = False

    def decide(self, inp: SupervisorInput) -> Decision:
        self.inner.reset()
        own = self.inner.decide(inp)
        behaviour = Behaviour.EXPLOITATION if self.exploit else Behaviour.EXPLORATION
        reason = own.reason if own.behaviour == behaviour else "policy"
        return replace(own, behaviour=behaviour, reason=reason)


class ChoosingExplorer(Explorer):
    """The built-in explorer, whose temporary goal an outside policy may set to one of
    the best open clusters it was offered; without a choice it goes its own way."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.offered: list = []  # the ParticleClusters behind the candidates, best first
        self.chosen = None  # the cluster the policy chose for this period, if any

    def offer(self, view: ExplorerView, time_s: float, inflation: float, capacity: int):
        """Features (K, F) and mask (K,) of the K best open clusters, best first."""
        features = np.zeros((CANDIDATES, len(CANDIDATE_FEATURES)))
        mask = np.zeros(CANDIDATES)
        clusters = self.open_clusters(view, time_s)
        self.offered = []
        if not clusters:
            return features, mask
        value, travel = self.cluster_values(clusters, view, capacity, inflation)
        order = np.argsort(-value, kind="stable")[:CANDIDATES]
        self.offered = [clusters[i] for i in order]
        for row, i in enumerate(order):
            offset = clusters[i].centre - view.centre
            features[row, : len(offset)] = offset
            features[row, 3:] = clusters[i].count, travel[i], value[i]
        mask[: len(order)] = 1.0
        return features, mask

    def choose(self, index: int) -> None:
        """0 leaves the goal to the explorer; k picks the k-th offered cluster (an index
        past those offered counts as 0)."""
        self.chosen = self.offered[index - 1] if 0 < index <= len(self.offered) else None

    def update(self, state, time_s: float, inflation: float, capacity: int):
        chosen, self.chosen = self.chosen, None
        current = state.temporary_goal
        if chosen is None or _same_cluster(current, chosen.members):
            return super().update(state, time_s, inflation, capacity)
        return TemporaryGoal(chosen.centre.copy(), "cluster", chosen.members, time_s, chosen.count)


def _same_cluster(goal: TemporaryGoal | None, members: np.ndarray) -> bool:
    return (
        goal is not None
        and goal.kind == "cluster"
        and np.array_equal(np.sort(goal.members), np.sort(members))
    )


def unexplored_share(navigator) -> float:
    """Share of the planner's cells the flock has not explored yet."""
    return 1.0 - float(np.mean(navigator.explored_cells()))


def exploring_alone(state: FlockState) -> bool:
    """Whether the explorer chooses goals now: formed, one formation, exploring."""
    return state.formed and state.exploring and len(state.formations) == 1

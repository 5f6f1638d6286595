"""Exploration/Exploitation supervisors (paper section 5, eq. 2-6, Figure 7).

Three supervisors share one interface, ``decide(SupervisorInput) -> Decision``:

- ``FuzzySupervisor``: the paper's blended criterion FD = min(mu_t, mu_D, mu_Q) against a
  threshold alpha (eq. 5-6).
- ``CrispSupervisor``: the bare conditions of eq. 2-4, a baseline without fuzziness.
- ``RulesSupervisor``: a small Mamdani rule base built around the paper's "RULE R_i".

All of them treat eq. 3 (D >= D_C) and eq. 4 (Q >= C(N)) as hard conditions, and all of them
latch Exploitation until ``reset()``: once the flock heads for the goal it stops exploring, so a
noisy FD hovering around alpha cannot make it oscillate between the two behaviours, and time
spent walking back into the workspace would only be lost against T_max.

``decide`` runs at a few Hz inside a simulation that must run far faster than real time, so the
membership functions are evaluated with numpy directly (bit-identical to ``skfuzzy.trapmf``)
rather than through ``skfuzzy.control``, which costs milliseconds per decision.
"""

from __future__ import annotations

import enum
from abc import ABC, abstractmethod
from dataclasses import dataclass, replace

import numpy as np
import skfuzzy as fuzz


class Behaviour(enum.IntEnum):
    """The flock's global behaviour (paper section 4)."""

    EXPLORATION = 0
    EXPLOITATION = 1


@dataclass(frozen=True)
class SupervisorInput:
    """What the flock knows when it decides; distances in metres, times in seconds."""

    time_s: float
    distance_to_goal: float  # D(t), eq. 2
    critical_distance: float  # D_C(t) = mean speed * (T_max - t), eq. 3; <= 0 past T_max
    collected: int  # Q(t)
    capacity_max: float  # C(N), eq. 4
    distance_to_temporary_goal: float | None = None  # None when no temporary goal is known
    arena_diagonal: float = 1.0  # scale for the distances of the rule base


@dataclass(frozen=True)
class Decision:
    """A behaviour plus the evidence behind it, so runs can be logged and plotted."""

    behaviour: Behaviour
    fd: float  # in [0, 1]; high means "keep exploring"
    mu_t: float
    mu_d: float
    mu_q: float
    reason: str  # fd_below_alpha | critical_distance | capacity | rules | explore | latched


def falling(x: float | np.ndarray, lo: float, hi: float) -> float | np.ndarray:
    """1 up to ``lo``, linear to 0 at ``hi``, 0 beyond: the right flank of ``skfuzzy.trapmf``.

    Same arithmetic as skfuzzy, so values agree bit for bit; works on scalars and arrays.
    A Python number (the supervisor's inputs, several a decision) takes the same float
    operations outside numpy, whose calls on one value cost microseconds each.
    """
    if isinstance(x, (int, float)):
        x = float(x)
        return float(x <= lo) if hi == lo else min(max((hi - x) / (hi - lo), 0.0), 1.0)
    x = np.asarray(x, dtype=float)
    y = (x <= lo).astype(float) if hi == lo else np.clip((hi - x) / (hi - lo), 0.0, 1.0)
    return float(y) if y.ndim == 0 else y


def _ratio_membership(num: float, den: float, breakpoints: tuple[float, float]) -> float:
    """Falling membership of num / den; 0 when den <= 0, since nothing is then left to use."""
    return falling(num / den, *breakpoints) if den > 0 else 0.0


def _breakpoints(name: str, pair: tuple[float, float]) -> tuple[float, float]:
    """Validate an (lo, hi) pair early, so a bad config fails at start-up, not mid-run."""
    lo, hi = (float(v) for v in pair)
    if not 0.0 <= lo <= hi:
        raise ValueError(f"{name} needs 0 <= lo <= hi, got {pair!r}")
    return lo, hi


class Supervisor(ABC):
    """Shared decision logic: hard conditions, the subclass's soft criterion, and the latch."""

    _soft_reason: str  # reason token when the soft criterion asks for Exploitation

    def __init__(self) -> None:
        self._latched = False

    def reset(self) -> None:
        """Forget a latched Exploitation, for a new episode."""
        self._latched = False

    def decide(self, inp: SupervisorInput) -> Decision:
        """Choose the behaviour; the memberships are always those of the current input."""
        fd, mu_t, mu_d, mu_q = self._grade(inp)
        reason = self._reason(inp, fd)
        self._latched = reason != "explore"
        behaviour = Behaviour.EXPLOITATION if self._latched else Behaviour.EXPLORATION
        return Decision(behaviour, fd, mu_t, mu_d, mu_q, reason)

    def _reason(self, inp: SupervisorInput, fd: float) -> str:
        """Why the flock exploits (first matching cause), or "explore"."""
        if self._latched:
            return "latched"
        if inp.distance_to_goal >= inp.critical_distance:
            return "critical_distance"
        if inp.collected >= inp.capacity_max:
            return "capacity"
        return self._soft_reason if self._soft_exploit(fd) else "explore"

    @abstractmethod
    def _grade(self, inp: SupervisorInput) -> tuple[float, float, float, float]:
        """Return (fd, mu_t, mu_d, mu_q) for the input."""

    @abstractmethod
    def _soft_exploit(self, fd: float) -> bool:
        """Whether the graded evidence alone asks for Exploitation."""


class FuzzySupervisor(Supervisor):
    """The paper's fuzzy decision: exploit when FD = min(mu_t, mu_D, mu_Q) < alpha (eq. 5-6).

    mu_t falls from 1 at t_min to 0 at t_max; mu_D and mu_Q fall over ``d_ratio`` and ``q_ratio``
    of D / D_C and Q / C(N), so the shapes carry over between arenas and flock sizes (Figure 7).
    """

    _soft_reason = "fd_below_alpha"

    def __init__(
        self,
        t_min: float,
        t_max: float,
        alpha: float,
        d_ratio: tuple[float, float] = (0.5, 1.0),
        q_ratio: tuple[float, float] = (0.5, 1.0),
    ) -> None:
        super().__init__()
        self.t_min, self.t_max = _breakpoints("(t_min, t_max)", (t_min, t_max))
        if self.t_max <= 0.0:
            raise ValueError(f"t_max must be positive, got {t_max!r}")
        if not 0.0 <= alpha <= 1.0:
            raise ValueError(f"alpha must lie in [0, 1], got {alpha!r}")
        self.alpha = float(alpha)
        self.d_ratio = _breakpoints("d_ratio", d_ratio)
        self.q_ratio = _breakpoints("q_ratio", q_ratio)

    def mu_t(self, t: float) -> float:
        """Elapsed time is Low (Figure 7a)."""
        return falling(t, self.t_min, self.t_max)

    def mu_d(self, d: float, d_c: float) -> float:
        """Distance to goal is small against the critical distance (Figure 7b)."""
        return _ratio_membership(d, d_c, self.d_ratio)

    def mu_q(self, q: float, c: float) -> float:
        """Collected quantity is small against the capacity (Figure 7c)."""
        return _ratio_membership(q, c, self.q_ratio)

    def membership_curves(self, n: int = 200) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """(x, mu) samples of the three functions, for plotting Figure 7."""
        t = np.linspace(0.0, 1.2 * self.t_max, n)
        r = np.linspace(0.0, 1.5, n)
        return {
            "t": (t, falling(t, self.t_min, self.t_max)),
            "D": (r, falling(r, *self.d_ratio)),
            "Q": (r.copy(), falling(r, *self.q_ratio)),
        }

    def _grade(self, inp: SupervisorInput) -> tuple[float, float, float, float]:
        mu_t = self.mu_t(inp.time_s)
        mu_d = self.mu_d(inp.distance_to_goal, inp.critical_distance)
        mu_q = self.mu_q(inp.collected, inp.capacity_max)
        return min(mu_t, mu_d, mu_q), mu_t, mu_d, mu_q

    def _soft_exploit(self, fd: float) -> bool:
        return fd < self.alpha


class CrispSupervisor(Supervisor):
    """Eq. 2-4 without fuzziness: exploit iff D >= D_C or Q >= C(N).

    The memberships are crisp indicators (t < t_max, D < D_C, Q < C(N)) kept for logging; fd is
    1.0 while exploring and 0.0 once exploiting.
    """

    def __init__(self, t_max: float) -> None:
        super().__init__()
        if t_max <= 0.0:
            raise ValueError(f"t_max must be positive, got {t_max!r}")
        self.t_max = float(t_max)

    def decide(self, inp: SupervisorInput) -> Decision:
        """As the base class, with fd tied to the behaviour since crisp evidence has no degrees."""
        decision = super().decide(inp)
        return replace(decision, fd=float(decision.behaviour is Behaviour.EXPLORATION))

    def _grade(self, inp: SupervisorInput) -> tuple[float, float, float, float]:
        mu_t = float(inp.time_s < self.t_max)
        mu_d = float(inp.distance_to_goal < inp.critical_distance)
        mu_q = float(inp.collected < inp.capacity_max)
        return min(mu_t, mu_d, mu_q), mu_t, mu_d, mu_q

    def _soft_exploit(self, fd: float) -> bool:
        return False


def _segment_weights(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Area and first-moment weights of samples on x, exact for a piecewise-linear function."""
    dx = np.diff(x)
    area = np.r_[dx, 0.0] / 2 + np.r_[0.0, dx] / 2
    moment = np.r_[dx * (2 * x[:-1] + x[1:]), 0.0] / 6 + np.r_[0.0, dx * (x[:-1] + 2 * x[1:])] / 6
    return area, moment


# Output universe of the rule base: "exploit degree". The two terms mirror each other, so the
# centroid exceeds 0.5 exactly when the strongest Exploitation rule beats the strongest
# Exploration rule.
EXPLOIT_UNIVERSE = np.linspace(0.0, 1.0, 201)
EXPLORE_TERM = fuzz.trapmf(EXPLOIT_UNIVERSE, [0.0, 0.0, 0.2, 0.5])
EXPLOIT_TERM = fuzz.trapmf(EXPLOIT_UNIVERSE, [0.5, 0.8, 1.0, 1.0])
_AREA_WEIGHTS, _MOMENT_WEIGHTS = _segment_weights(EXPLOIT_UNIVERSE)


class RulesSupervisor(Supervisor):
    """Mamdani rule base (min for AND and implication, max aggregation, centroid).

    Terms, each "Low" falling and its complement rising:

    - time Low: t over (t_min, t_max); collected Low: Q / C(N) over ``q_ratio``;
    - reach Ample: D / D_C over ``d_ratio`` (the fuzzy form of eq. 3);
    - goal Near, temporary goal Near: distance / arena diagonal over ``near``; an unknown
      temporary goal is Far.

    Rules:

    1. time Low AND collected Low AND goal Far AND temporary goal Near -> Exploration (paper)
    2. time Low AND collected Low AND reach Ample -> Exploration (eq. 5 as a rule)
    3. collected Low AND reach Ample AND temporary goal Near -> Exploration (a detour that fits
       in the remaining time; reach already accounts for the clock)
    4. time High -> Exploitation
    5. collected High -> Exploitation
    6. reach Tight -> Exploitation

    ``fd`` reports 1 - exploit degree, so that, as for the other supervisors, a high fd means
    exploring; the flock exploits when the exploit degree exceeds 0.5, so a tie explores, as
    FD == alpha does in eq. 6. mu_t, mu_d and mu_q are time Low, reach Ample and collected Low.
    """

    _soft_reason = "rules"

    def __init__(
        self,
        t_min: float,
        t_max: float,
        d_ratio: tuple[float, float] = (0.5, 1.0),
        q_ratio: tuple[float, float] = (0.5, 1.0),
        near: tuple[float, float] = (0.1, 0.3),
    ) -> None:
        super().__init__()
        self.t_min, self.t_max = _breakpoints("(t_min, t_max)", (t_min, t_max))
        if self.t_max <= 0.0:
            raise ValueError(f"t_max must be positive, got {t_max!r}")
        self.d_ratio = _breakpoints("d_ratio", d_ratio)
        self.q_ratio = _breakpoints("q_ratio", q_ratio)
        self.near = _breakpoints("near", near)

    def _grade(self, inp: SupervisorInput) -> tuple[float, float, float, float]:
        time_low = falling(inp.time_s, self.t_min, self.t_max)
        collected_low = _ratio_membership(inp.collected, inp.capacity_max, self.q_ratio)
        reach_ample = _ratio_membership(inp.distance_to_goal, inp.critical_distance, self.d_ratio)
        goal_far = 1.0 - _ratio_membership(inp.distance_to_goal, inp.arena_diagonal, self.near)
        temp = inp.distance_to_temporary_goal
        temp_near = 0.0 if temp is None else _ratio_membership(temp, inp.arena_diagonal, self.near)
        explore = max(
            min(time_low, collected_low, goal_far, temp_near),
            min(time_low, collected_low, reach_ample),
            min(collected_low, reach_ample, temp_near),
        )
        exploit = max(1.0 - time_low, 1.0 - collected_low, 1.0 - reach_ample)
        return 1.0 - _centroid(explore, exploit), time_low, reach_ample, collected_low

    def _soft_exploit(self, fd: float) -> bool:
        return fd < 0.5


def _centroid(explore: float, exploit: float) -> float:
    """Centroid of the clipped, max-aggregated output terms on the fixed universe.

    Exact when the clip levels fall on grid points, within 1e-4 otherwise. Rules 4-6 complement
    antecedents of rules 2-3, so some rule always fires and the aggregate never vanishes.
    """
    if explore == exploit:
        return 0.5  # exact by the terms' symmetry; rounding noise must not break the tie
    aggregate = np.maximum(np.minimum(explore, EXPLORE_TERM), np.minimum(exploit, EXPLOIT_TERM))
    return float(_MOMENT_WEIGHTS @ aggregate / (_AREA_WEIGHTS @ aggregate))


def make_supervisor(config) -> Supervisor:
    """Build the supervisor named by ``config.kind`` ("fuzzy", "crisp" or "rules")."""
    if config.kind == "fuzzy":
        return FuzzySupervisor(
            config.t_min, config.t_max, config.alpha, tuple(config.d_ratio), tuple(config.q_ratio)
        )
    if config.kind == "crisp":
        return CrispSupervisor(config.t_max)
    if config.kind == "rules":
        return RulesSupervisor(
            config.t_min, config.t_max, tuple(config.d_ratio), tuple(config.q_ratio)
        )
    raise ValueError(f"unknown supervisor kind {config.kind!r}; use fuzzy, crisp or rules")

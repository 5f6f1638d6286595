"""Tests for the Exploration/Exploitation supervisors (paper eq. 2-6, Figure 7)."""

from __future__ import annotations

import itertools
from types import SimpleNamespace

import numpy as np
import pytest
import skfuzzy as fuzz
from skfuzzy import control as ctrl

from socs_mj.control.supervisor import (
    EXPLOIT_TERM,
    EXPLOIT_UNIVERSE,
    EXPLORE_TERM,
    Behaviour,
    CrispSupervisor,
    FuzzySupervisor,
    RulesSupervisor,
    SupervisorInput,
    falling,
    make_supervisor,
)

EXPLORE_ONLY = 13 / 70  # centroid of EXPLORE_TERM alone: moment 0.065 over area 0.35
EXPLOIT_ONLY = 57 / 70  # its mirror image


def inp(t=0.0, d=10.0, d_c=100.0, q=0, c=20.0, temp=None, diag=100.0):
    """A SupervisorInput with harmless defaults: early, near the goal, empty."""
    return SupervisorInput(t, d, d_c, q, c, temp, diag)


@pytest.fixture
def fuzzy():
    return FuzzySupervisor(t_min=100.0, t_max=400.0, alpha=0.5)


# --- membership functions ---------------------------------------------------------------------


@pytest.mark.parametrize("lo, hi", [(0.5, 1.0), (100.0, 400.0), (0.3, 0.3)])
def test_falling_matches_skfuzzy_trapmf_bit_for_bit(lo, hi):
    x = np.linspace(-1.0, 2.0 * hi + 1.0, 1001)
    x = np.union1d(x, [lo, hi])
    expected = fuzz.trapmf(x, [x[0], x[0], lo, hi])
    np.testing.assert_array_equal(falling(x, lo, hi), expected)
    assert [falling(v, lo, hi) for v in x] == expected.tolist()
    assert [falling(v, lo, hi) for v in x.tolist()] == expected.tolist()  # Python floats
    assert [falling(v, lo, hi) for v in range(-1, 3)] == falling(np.arange(-1, 3), lo, hi).tolist()
    assert np.isnan(falling(float("nan"), lo, hi)) == np.isnan(falling(np.array(np.nan), lo, hi))


@pytest.mark.parametrize(
    "t, mu", [(0.0, 1.0), (100.0, 1.0), (175.0, 0.75), (250.0, 0.5), (400.0, 0.0), (500.0, 0.0)]
)
def test_mu_t_breakpoints_and_midpoints(fuzzy, t, mu):
    assert fuzzy.mu_t(t) == mu


@pytest.mark.parametrize(
    "d, d_c, mu",
    [(40.0, 100.0, 1.0), (50.0, 100.0, 1.0), (75.0, 100.0, 0.5), (100.0, 100.0, 0.0)]
    + [(150.0, 100.0, 0.0), (10.0, 0.0, 0.0), (10.0, -5.0, 0.0)],
)
def test_mu_d_on_ratio_to_critical_distance(fuzzy, d, d_c, mu):
    assert fuzzy.mu_d(d, d_c) == mu


def test_mu_d_follows_custom_ratio():
    sup = FuzzySupervisor(100.0, 400.0, 0.5, d_ratio=(0.2, 0.6))
    assert sup.mu_d(40.0, 100.0) == pytest.approx(0.5, abs=1e-12)
    assert sup.mu_d(20.0, 100.0) == 1.0
    assert sup.mu_d(60.0, 100.0) == 0.0


@pytest.mark.parametrize(
    "q, c, mu", [(5, 20.0, 1.0), (10, 20.0, 1.0), (15, 20.0, 0.5), (20, 20.0, 0.0), (3, 0.0, 0.0)]
)
def test_mu_q_on_ratio_to_capacity(fuzzy, q, c, mu):
    assert fuzzy.mu_q(q, c) == mu


def test_membership_curves_shapes_ranges_and_monotonicity(fuzzy):
    curves = fuzzy.membership_curves(n=50)
    assert set(curves) == {"t", "D", "Q"}
    assert curves["t"][0][-1] == 480.0
    assert curves["D"][0][-1] == 1.5 and curves["Q"][0][-1] == 1.5
    for x, mu in curves.values():
        assert x.shape == mu.shape == (50,)
        assert x[0] == 0.0
        assert mu[0] == 1.0 and mu[-1] == 0.0
        assert np.all(np.diff(mu) <= 0.0)
    t, mu_t = curves["t"]
    np.testing.assert_array_equal(mu_t, fuzz.trapmf(t, [0.0, 0.0, 100.0, 400.0]))
    r, mu_d = curves["D"]
    np.testing.assert_array_equal(mu_d, fuzz.trapmf(r, [0.0, 0.0, 0.5, 1.0]))
    assert fuzzy.membership_curves()["t"][0].shape == (200,)


# --- fuzzy supervisor (eq. 5-6) ---------------------------------------------------------------


def test_fd_is_min_of_memberships(fuzzy):
    decision = fuzzy.decide(inp(t=175.0, d=70.0, q=11))
    assert decision.mu_t == 0.75
    assert decision.mu_d == pytest.approx(0.6, abs=1e-12)
    assert decision.mu_q == pytest.approx(0.9, abs=1e-12)
    assert decision.fd == decision.mu_d
    assert decision.behaviour is Behaviour.EXPLORATION
    assert decision.reason == "explore"


@pytest.mark.parametrize(
    "t, behaviour, reason",
    [
        (249.7, Behaviour.EXPLORATION, "explore"),
        (250.0, Behaviour.EXPLORATION, "explore"),  # FD == alpha explores (eq. 6)
        (250.3, Behaviour.EXPLOITATION, "fd_below_alpha"),
    ],
)
def test_switches_exactly_at_alpha(fuzzy, t, behaviour, reason):
    decision = fuzzy.decide(inp(t=t))
    assert decision.behaviour is behaviour
    assert decision.reason == reason


def test_critical_distance_forces_exploitation_despite_high_fd():
    sup = FuzzySupervisor(100.0, 400.0, 0.3, d_ratio=(0.5, 2.0))
    assert sup.decide(inp(d=99.9)).behaviour is Behaviour.EXPLORATION
    decision = sup.decide(inp(d=100.0))
    assert decision.fd == pytest.approx(2 / 3, abs=1e-12)
    assert decision.behaviour is Behaviour.EXPLOITATION
    assert decision.reason == "critical_distance"


def test_capacity_forces_exploitation_despite_high_fd():
    sup = FuzzySupervisor(100.0, 400.0, 0.3, q_ratio=(0.5, 2.0))
    assert sup.decide(inp(q=19)).behaviour is Behaviour.EXPLORATION
    decision = sup.decide(inp(q=20))
    assert decision.fd == pytest.approx(2 / 3, abs=1e-12)
    assert decision.behaviour is Behaviour.EXPLOITATION
    assert decision.reason == "capacity"


def test_past_t_max_the_critical_distance_is_non_positive_and_exploits(fuzzy):
    decision = fuzzy.decide(inp(t=420.0, d=0.0, d_c=-10.0))
    assert (decision.behaviour, decision.reason) == (Behaviour.EXPLOITATION, "critical_distance")
    assert (decision.fd, decision.mu_t, decision.mu_d) == (0.0, 0.0, 0.0)


def test_exploitation_latches_until_reset(fuzzy):
    assert fuzzy.decide(inp(t=300.0)).reason == "fd_below_alpha"
    decision = fuzzy.decide(inp(t=0.0))
    assert decision.behaviour is Behaviour.EXPLOITATION
    assert decision.reason == "latched"
    assert (decision.fd, decision.mu_t, decision.mu_d, decision.mu_q) == (1.0, 1.0, 1.0, 1.0)
    fuzzy.reset()
    decision = fuzzy.decide(inp(t=0.0))
    assert (decision.behaviour, decision.reason) == (Behaviour.EXPLORATION, "explore")


@pytest.mark.parametrize(
    "kwargs",
    [
        {"t_min": 100.0, "t_max": 400.0, "alpha": 1.5},
        {"t_min": 500.0, "t_max": 400.0, "alpha": 0.5},
        {"t_min": 0.0, "t_max": 0.0, "alpha": 0.5},
        {"t_min": 100.0, "t_max": 400.0, "alpha": 0.5, "d_ratio": (1.0, 0.5)},
        {"t_min": 100.0, "t_max": 400.0, "alpha": 0.5, "q_ratio": (-0.1, 0.5)},
    ],
)
def test_bad_parameters_are_rejected(kwargs):
    with pytest.raises(ValueError):
        FuzzySupervisor(**kwargs)


# --- crisp supervisor (eq. 2-4) ---------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, behaviour, reason, mus",
    [
        ({"t": 300.0, "d": 99.0, "q": 19}, Behaviour.EXPLORATION, "explore", (1.0, 1.0, 1.0)),
        ({"d": 100.0}, Behaviour.EXPLOITATION, "critical_distance", (1.0, 0.0, 1.0)),
        ({"q": 20}, Behaviour.EXPLOITATION, "capacity", (1.0, 1.0, 0.0)),
        (
            {"t": 400.0, "d": 0.0, "d_c": 0.0},
            Behaviour.EXPLOITATION,
            "critical_distance",
            (0.0, 0.0, 1.0),
        ),
    ],
)
def test_crisp_cases(kwargs, behaviour, reason, mus):
    decision = CrispSupervisor(t_max=400.0).decide(inp(**kwargs))
    assert (decision.behaviour, decision.reason) == (behaviour, reason)
    assert (decision.mu_t, decision.mu_d, decision.mu_q) == mus
    assert decision.fd == (1.0 if behaviour is Behaviour.EXPLORATION else 0.0)


def test_crisp_latches_with_fd_zero_and_resets():
    sup = CrispSupervisor(t_max=400.0)
    sup.decide(inp(q=20))
    decision = sup.decide(inp())
    assert (decision.behaviour, decision.reason) == (Behaviour.EXPLOITATION, "latched")
    assert decision.fd == 0.0
    assert (decision.mu_t, decision.mu_d, decision.mu_q) == (1.0, 1.0, 1.0)
    sup.reset()
    assert sup.decide(inp()).fd == 1.0


# --- rules supervisor -------------------------------------------------------------------------


@pytest.fixture
def rules():
    return RulesSupervisor(t_min=100.0, t_max=400.0)


def test_rules_paper_rule_explores_when_early_empty_far_with_a_near_temporary_goal(rules):
    # Reach is tight (rule 6 at 0.8), so only the paper's rule 1 (at 1.0) keeps it exploring.
    decision = rules.decide(inp(d=90.0, d_c=100.0, temp=5.0))
    assert decision.behaviour is Behaviour.EXPLORATION
    assert decision.mu_d == pytest.approx(0.2, abs=1e-12)
    assert 1.0 - decision.fd > EXPLORE_ONLY
    assert rules.decide(inp(d=90.0, d_c=100.0, temp=None)).reason == "rules"


def test_rules_explore_early_and_empty(rules):
    decision = rules.decide(inp(d=10.0, d_c=400.0))
    assert (decision.behaviour, decision.reason) == (Behaviour.EXPLORATION, "explore")
    assert decision.fd == pytest.approx(1.0 - EXPLORE_ONLY, abs=1e-12)
    assert (decision.mu_t, decision.mu_d, decision.mu_q) == (1.0, 1.0, 1.0)


def test_rules_exploit_when_late(rules):
    # D_C deliberately left large so that only the time rule speaks.
    decision = rules.decide(inp(t=400.0, d=10.0, d_c=1000.0))
    assert (decision.behaviour, decision.reason) == (Behaviour.EXPLOITATION, "rules")
    assert decision.fd == pytest.approx(1.0 - EXPLOIT_ONLY, abs=1e-12)


def test_rules_tie_explores(rules):
    # Rule 3 (near temporary goal, ample reach) and rule 4 (late) both fire fully.
    decision = rules.decide(inp(t=400.0, d=10.0, d_c=1000.0, temp=5.0))
    assert decision.fd == 0.5
    assert decision.behaviour is Behaviour.EXPLORATION


def test_rules_exploit_when_nearly_full(rules):
    decision = rules.decide(inp(q=19, temp=5.0))
    assert decision.mu_q == pytest.approx(0.1, abs=1e-12)
    assert (decision.behaviour, decision.reason) == (Behaviour.EXPLOITATION, "rules")


def test_rules_near_temporary_goal_justifies_a_late_detour_within_reach(rules):
    late = inp(t=360.0, d=10.0, d_c=100.0)
    assert rules.decide(late).behaviour is Behaviour.EXPLOITATION
    rules.reset()
    assert rules.decide(inp(t=360.0, d=10.0, d_c=100.0, temp=5.0)).reason == "explore"


def test_rules_hard_conditions_and_latch(rules):
    assert rules.decide(inp(q=20)).reason == "capacity"
    assert rules.decide(inp()).reason == "latched"
    rules.reset()
    assert rules.decide(inp(d=100.0, d_c=100.0, temp=5.0)).reason == "critical_distance"


def _skfuzzy_rule_base() -> ctrl.ControlSystemSimulation:
    """The same rule base written with skfuzzy.control, on normalised universes."""
    ratio = np.linspace(0.0, 1.5, 151)

    def variable(label, universe, low, high, breakpoints):
        var = ctrl.Antecedent(universe, label)
        lo, hi = breakpoints
        var[low] = fuzz.trapmf(universe, [universe[0], universe[0], lo, hi])
        var[high] = fuzz.trapmf(universe, [lo, hi, universe[-1], universe[-1]])
        return var

    time_ = variable("time", np.arange(0.0, 481.0), "low", "high", (100.0, 400.0))
    collected = variable("collected", ratio, "low", "high", (0.5, 1.0))
    reach = variable("reach", ratio, "ample", "tight", (0.5, 1.0))
    goal = variable("goal", ratio, "near", "far", (0.1, 0.3))
    temp = variable("temp", ratio, "near", "far", (0.1, 0.3))
    out = ctrl.Consequent(EXPLOIT_UNIVERSE, "exploit", defuzzify_method="centroid")
    out["explore"] = EXPLORE_TERM
    out["exploit"] = EXPLOIT_TERM
    rules = [
        ctrl.Rule(time_["low"] & collected["low"] & goal["far"] & temp["near"], out["explore"]),
        ctrl.Rule(time_["low"] & collected["low"] & reach["ample"], out["explore"]),
        ctrl.Rule(collected["low"] & reach["ample"] & temp["near"], out["explore"]),
        ctrl.Rule(time_["high"], out["exploit"]),
        ctrl.Rule(collected["high"], out["exploit"]),
        ctrl.Rule(reach["tight"], out["exploit"]),
    ]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


def _reference_exploit(sim, t, q_ratio, r_ratio, g_ratio, s_ratio) -> float:
    """skfuzzy's exploit degree, NaN when no rule fires (skfuzzy then omits the output key)."""
    sim.inputs({"time": t, "collected": q_ratio, "reach": r_ratio, "goal": g_ratio})
    sim.input["temp"] = s_ratio
    sim.compute()
    try:
        return sim.output["exploit"]
    except KeyError:
        return float("nan")


def test_rules_agree_with_skfuzzy_control(rules):
    sim = _skfuzzy_rule_base()
    diag, cap = 100.0, 20.0
    grid = itertools.product(
        [0.0, 130.0, 250.0, 370.0, 450.0],  # t
        [0, 11, 14, 19],  # Q
        [0.3, 0.65, 0.8, 1.2],  # D / D_C
        [0.05, 0.2, 0.4],  # D / diag
        [None, 0.05, 0.2],  # temporary goal / diag
    )
    for t, q, r, g, s in grid:
        d = g * diag
        rules.reset()
        got = 1.0 - rules.decide(inp(t, d, d / r, q, cap, None if s is None else s * diag)).fd
        expected = _reference_exploit(sim, t, q / cap, r, g, 1.5 if s is None else s)
        assert not np.isnan(expected), "no rule fired"
        assert got == pytest.approx(expected, abs=5e-3), (t, q, r, g, s)


# --- factory ----------------------------------------------------------------------------------


def _config(kind):
    return SimpleNamespace(
        kind=kind, alpha=0.3, t_min=120.0, t_max=400.0, d_ratio=[0.4, 0.9], q_ratio=[0.6, 1.0]
    )


def test_make_supervisor_fuzzy():
    sup = make_supervisor(_config("fuzzy"))
    assert isinstance(sup, FuzzySupervisor)
    assert (sup.t_min, sup.t_max, sup.alpha) == (120.0, 400.0, 0.3)
    assert (sup.d_ratio, sup.q_ratio) == ((0.4, 0.9), (0.6, 1.0))


def test_make_supervisor_crisp():
    sup = make_supervisor(_config("crisp"))
    assert isinstance(sup, CrispSupervisor)
    assert sup.t_max == 400.0


def test_make_supervisor_rules():
    sup = make_supervisor(_config("rules"))
    assert isinstance(sup, RulesSupervisor)
    assert (sup.t_min, sup.t_max) == (120.0, 400.0)
    assert (sup.d_ratio, sup.q_ratio) == ((0.4, 0.9), (0.6, 1.0))


def test_make_supervisor_rejects_unknown_kind():
    with pytest.raises(ValueError, match="learned"):
        make_supervisor(_config("learned"))

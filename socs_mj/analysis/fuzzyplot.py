"""`socs plot-fuzzy`: the fuzzy supervisor's membership functions (the paper's Figure 7)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from socs_mj.config import Scenario
from socs_mj.control.supervisor import FuzzySupervisor  # noqa: E402


def supervisor_for(scenario: Scenario) -> FuzzySupervisor:
    """The fuzzy supervisor with the scenario's parameters (whatever kind it runs)."""
    s = scenario.supervisor
    return FuzzySupervisor(s.t_min, s.t_max, s.alpha, tuple(s.d_ratio), tuple(s.q_ratio))


def draw_membership(scenario: Scenario, path: str | Path) -> None:
    """Three panels: mu_t(t), mu_D(D / D_C) and mu_Q(Q / C(N)), with alpha marked."""
    supervisor = supervisor_for(scenario)
    curves = supervisor.membership_curves()
    panels = (
        ("t", "(a) elapsed time is Low", "t (s)", (supervisor.t_min, supervisor.t_max)),
        ("D", "(b) distance to goal is Small", "D / D_C", supervisor.d_ratio),
        ("Q", "(c) collected quantity is Small", "Q / C(N)", supervisor.q_ratio),
    )
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.4), sharey=True)
    for ax, (key, title, xlabel, (lo, hi)) in zip(axes, panels, strict=True):
        x, mu = curves[key]
        ax.plot(x, mu, color="navy", lw=2)
        ax.fill_between(x, 0, mu, color="navy", alpha=0.12)
        ax.axhline(
            supervisor.alpha, color="crimson", ls=":", lw=1.2, label=f"α = {supervisor.alpha:g}"
        )
        for value in (lo, hi):
            ax.axvline(value, color="0.6", lw=0.8, ls="--")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel(xlabel)
        ax.set_xlim(x[0], x[-1])
        ax.set_ylim(-0.03, 1.05)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("membership μ")
    axes[0].legend(loc="lower left", fontsize=8)
    kind = scenario.supervisor.kind
    note = "" if kind == "fuzzy" else f" (scenario runs the {kind} supervisor)"
    fig.suptitle(
        f"{scenario.name}: fuzzy supervisor memberships, FD = min(μ_t, μ_D, μ_Q){note}",
        fontsize=11,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)

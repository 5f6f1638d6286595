"""Workspaces nobody tuned for: families of random, solvable scenarios, each written as a
commented TOML file from a seed (`socs generate`). The families and their ranges are in
socs_mj.analysis.workspaces.families."""

from socs_mj.analysis.workspaces.families import FAMILIES, Family
from socs_mj.analysis.workspaces.generator import (
    PLACEMENTS,
    flock_width,
    generate,
    placements,
    solvable,
    t_max_for,
)

__all__ = [
    "FAMILIES",
    "PLACEMENTS",
    "Family",
    "flock_width",
    "generate",
    "placements",
    "solvable",
    "t_max_for",
]

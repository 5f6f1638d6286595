"""Scenes of any size for the speed benchmarks: the paper's Figure 8 workspace, scaled.

`scaled_scenario(robots, particles)` stretches `paper_fig8` to an arena of
20 (M / 64)^0.2 m a side (20 m for 64 particles, 30 m for 500, 40 m for 2,000): the
obstacles, the goal and the six cluster centres move with it, the depot grows to hold
the robots, each cluster gets its share of the particles at the paper's density
(its spread grows with the square root of its count), and T_max and t_min grow with
the side. Every size is then the same task, only bigger, so timings compare.
"""

from __future__ import annotations

import math

from socs_mj.config import Scenario, load_scenario

BASE = "paper_fig8"
BASE_SIDE = 20.0
BASE_PARTICLES = 64
BASE_ROBOTS = 11
SIDE_EXPONENT = 0.2  # 64 -> 20 m, 500 -> 30 m, 2000 -> 40 m
DEPOT_MARGIN = 0.5  # m between the depot and the arena's south and east walls


def arena_side(particles: int) -> float:
    """Arena side (m) for a scene of `particles` particles, to the metre."""
    return float(round(BASE_SIDE * max(particles / BASE_PARTICLES, 1.0) ** SIDE_EXPONENT))


def _shares(total: int, weights: list[int]) -> list[int]:
    """`total` split in proportion to `weights`, largest remainders first (sums exactly)."""
    raw = [total * w / sum(weights) for w in weights]
    counts = [math.floor(r) for r in raw]
    for k in sorted(range(len(raw)), key=lambda k: counts[k] - raw[k])[: total - sum(counts)]:
        counts[k] += 1
    return counts


def scaled_scenario(robots: int, particles: int, extra: dict | None = None) -> Scenario:
    """`paper_fig8` with `robots` robots and `particles` particles, its arena scaled;
    `extra` overrides other keys (e.g. the physics step)."""
    base = load_scenario(BASE)
    side = arena_side(particles)
    s = side / BASE_SIDE
    grow = math.sqrt(max(robots / BASE_ROBOTS, 1.0))
    depot = [size * grow for size in base.depot.size]
    counts = _shares(particles, [c.count for c in base.particles.clusters])
    clusters = [
        {
            "center": [v * s for v in c.center],
            "count": count,
            "spread": c.spread * math.sqrt(max(count / c.count, 1.0)),
        }
        for c, count in zip(base.particles.clusters, counts, strict=True)
        if count
    ]
    overrides = {
        "name": f"scaled_{robots}x{particles}",
        "arena.size": [side, side],
        "robots.count": robots,
        "depot.size": depot,
        "depot.center": [side - DEPOT_MARGIN - depot[0] / 2, DEPOT_MARGIN + depot[1] / 2],
        "goal.center": [v * s for v in base.goal.center],
        "obstacles": [
            {"polygon": [[x * s, y * s] for x, y in obstacle.polygon]}
            for obstacle in base.obstacles
        ],
        "particles.clusters": clusters,
        "supervisor.t_max": base.supervisor.t_max * s,
        "supervisor.t_min": base.supervisor.t_min * s,
        "supervisor.q_min": "auto",
    }
    return load_scenario(BASE, overrides | (extra or {}))

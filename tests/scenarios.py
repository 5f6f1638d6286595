"""Small scenarios the tests share, as TOML text."""

from __future__ import annotations


def tiny(
    name: str,
    seed: int,
    points,
    t_min: float,
    t_max: float,
    q_min: int,
    goal=(4.0, 5.0),
    goal_radius: float = 1.0,
    obstacles=(),
) -> str:
    """8 x 8 m, 3 robots, static particles at `points`, the goal near the middle.

    The controller keys are written out as the defaults were when these small cases
    were made, so what the tests built on them check stays what it was.
    """
    particles = "".join(f"[[particles.points]]\nposition = [{x}, {y}]\n" for x, y in points)
    walls = "".join(f"[[obstacles]]\npolygon = {[list(v) for v in poly]}\n" for poly in obstacles)
    return f"""
name = "{name}"
seed = {seed}
[arena]
size = [8.0, 8.0]
[robots]
count = 3
[depot]
center = [6.5, 1.0]
size = [1.5, 1.0]
[goal]
center = [{goal[0]}, {goal[1]}]
radius = {goal_radius}
[particles]
motion = "static"
{particles}[supervisor]
t_min = {t_min}
t_max = {t_max}
q_min = {q_min}
alpha = 0.5
[sim]
control_hz = 10.0
supervisor_hz = 2.0
[flock]
d_rmin = 0.6
d_rmax = 1.2
{walls}"""


def small_flock(name: str, t_max: float) -> str:
    """8 x 8 m, 6 robots and one cluster of 8 moving particles, every controller key at
    its default: a whole run in a few seconds."""
    return f"""
name = "{name}"
[arena]
size = [8.0, 8.0]
[robots]
count = 6
[depot]
center = [4.0, 1.0]
size = [3.0, 1.5]
[goal]
center = [4.0, 6.5]
radius = 1.0
[supervisor]
t_max = {t_max}
[[particles.clusters]]
center = [2.0, 4.0]
count = 8
spread = 0.4
"""

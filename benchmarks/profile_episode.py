"""Profile one episode with cProfile, after a first episode has warmed the caches.

numba loads its compiled kernels and the planners build their tables on an episode's
first ticks; a profile of that episode would show start-up, not the control loop.

    MUJOCO_GL=disable python benchmarks/profile_episode.py [SCENARIO] [--sort tottime] [--top 30]
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats

os.environ.setdefault("MUJOCO_GL", "disable")

from socs_mj.config import load_scenario  # noqa: E402
from socs_mj.env.task import environment  # noqa: E402


def run(env) -> None:
    """From reset to the last step (the environment is built outside the profile)."""
    step = env.reset()
    while not step.last():
        step = env.step()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="paper_fig8", help="name or TOML path")
    parser.add_argument("--seed", type=int, help="episode seed (default: the scenario's)")
    parser.add_argument("--sort", default="tottime", help="pstats key (tottime, cumulative)")
    parser.add_argument("--top", type=int, default=30, help="lines to print")
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario)
    seed = scenario.seed if args.seed is None else args.seed
    run(environment(scenario, seed))
    env = environment(scenario, seed)
    profile = cProfile.Profile()
    profile.runcall(run, env)
    pstats.Stats(profile).sort_stats(args.sort).print_stats(args.top)


if __name__ == "__main__":
    main()

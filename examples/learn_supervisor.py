"""Learn when to stop exploring: the cross-entropy method through `supervisor` mode.

The policy is examples/supervisor_policy.py's LinearSupervisor: it exploits when eq. 3-4
force it or when weights · (t/T_max, D/D_C, Q/C, temporary goal distance, unexplored
share, 1) > 0. The cross-entropy method samples weight vectors around a mean, runs each
on the same training workspaces (generated, `socs generate FAMILY --seed K`), and
moves the mean to the best few. Episodes run through the sweep executor, --jobs at
a time.

Then the best weights found and the scenario's own fuzzy supervisor run on held-out
workspaces (other workspace seeds, other episode seeds). It prints both medians of the
net score with 95% bootstrap intervals, and saves the weights where
supervisor_policy.py finds them:

    MUJOCO_GL=disable python examples/learn_supervisor.py [--jobs 2]
    cd examples && socs run paper_fig8 --control supervisor --policy supervisor_policy:policy
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")
sys.path.insert(0, str(Path(__file__).parent))  # supervisor_policy, for the workers too

import numpy as np  # noqa: E402
from supervisor_policy import FEATURES, WEIGHTS_FILE, LinearSupervisor  # noqa: E402

from socs_mj.analysis.sweep import BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED, Run, execute  # noqa: E402
from socs_mj.analysis.workspaces import generate  # noqa: E402
from socs_mj.config import parse_scenario  # noqa: E402
from socs_mj.env.rollout import run_episode  # noqa: E402

# Exploit once 80% of T_max has passed: where the search starts.
START = np.array([1.0, 0.0, 0.0, 0.0, 0.0, -0.8])
SPREAD = np.array([0.5, 0.5, 0.5, 0.5, 0.5, 0.3])
MIN_SPREAD = 0.05  # the sampling spread never collapses below this
HELD_OUT_WORKSPACES = 1000  # held-out workspace seeds start here
HELD_OUT_EPISODES = 500  # and their episode seeds here


def workspaces(families: list[str], count: int, first: int) -> list[tuple]:
    """`count` generated scenarios, cycling through `families`, workspace seeds from
    `first`; each with its episode seed."""
    chosen = []
    for k in range(count):
        family, seed = families[k % len(families)], first + k // len(families)
        scenario = parse_scenario(generate(family, seed), source=f"{family}-{seed}.toml")
        chosen.append((scenario, first + k))
    return chosen


def episode(run: Run) -> dict:
    """One supervisor-mode episode: the weights in `run.values`, or the fuzzy supervisor."""
    weights = dict(run.values).get("weights")
    policy = None if weights is None else (lambda env: LinearSupervisor(env, weights))
    summary = run_episode(run.scenario, run.seed, control="supervisor", policy=policy).summary
    return {"net_score": summary["net_score"], "name": run.scenario.name}


def scores(candidates, cases, jobs: int) -> np.ndarray:
    """Net score (candidates x cases); a candidate None is the fuzzy supervisor."""
    runs = [
        Run(scenario, seed, values=() if w is None else (("weights", tuple(w)),))
        for w in candidates
        for scenario, seed in cases
    ]
    rows = execute(runs, jobs=jobs, work=episode)
    return np.array([row["net_score"] for row in rows]).reshape(len(candidates), len(cases))


def cross_entropy(cases, args, rng) -> tuple[np.ndarray, float]:
    """The best weights any iteration evaluated, and their mean training score."""
    mean, spread = START.copy(), SPREAD.copy()
    best, best_score = START.copy(), -np.inf
    for iteration in range(args.iterations):
        population = mean + spread * rng.standard_normal((args.population, len(FEATURES)))
        population[0] = mean
        score = scores(population, cases, args.jobs).mean(axis=1)
        order = np.argsort(-score, kind="stable")
        elite = population[order[: args.elite]]
        mean, spread = elite.mean(axis=0), np.maximum(elite.std(axis=0), MIN_SPREAD)
        if score[order[0]] > best_score:
            best, best_score = population[order[0]].copy(), float(score[order[0]])
        print(
            f"iteration {iteration + 1}/{args.iterations}: best {score[order[0]]:.1f}, "
            f"mean of the population {score.mean():.1f}, best so far {best_score:.1f}",
            flush=True,
        )
    return best, best_score


def median_interval(values: np.ndarray) -> tuple[float, float, float]:
    """The median and a 95% percentile bootstrap interval of it."""
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    resampled = values[rng.integers(0, len(values), (BOOTSTRAP_RESAMPLES, len(values)))]
    low, high = np.percentile(np.median(resampled, axis=1), [2.5, 97.5])
    return float(np.median(values)), float(low), float(high)


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--families", default="open,walls", help="workspace families")
    parser.add_argument("--train", type=int, default=6, help="training workspaces")
    parser.add_argument("--test", type=int, default=16, help="held-out workspaces")
    parser.add_argument("--iterations", type=int, default=4)
    parser.add_argument("--population", type=int, default=8)
    parser.add_argument("--elite", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=2, help="episodes at a time")
    parser.add_argument("--seed", type=int, default=0, help="seed of the search's sampling")
    parser.add_argument("--out", type=Path, default=WEIGHTS_FILE, help="weights file")
    return parser.parse_args()


def main() -> None:
    args = parse_args()
    started = time.perf_counter()
    families = args.families.split(",")
    train = workspaces(families, args.train, 0)
    held_out = workspaces(families, args.test, HELD_OUT_WORKSPACES)
    held_out = [(scenario, HELD_OUT_EPISODES + k) for k, (scenario, _) in enumerate(held_out)]
    weights, train_score = cross_entropy(train, args, np.random.default_rng(args.seed))
    learned, fuzzy = scores([weights, None], held_out, args.jobs)
    result = {
        "weights": [round(float(w), 6) for w in weights],
        "features": list(FEATURES),
        "training": {"workspaces": [s.name for s, _ in train], "mean_net": train_score},
        "held_out": {
            "workspaces": [s.name for s, _ in held_out],
            "learned_net": learned.tolist(),
            "fuzzy_net": fuzzy.tolist(),
        },
        "wall_s": round(time.perf_counter() - started, 1),
    }
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    for name, values in (("learned", learned), ("fuzzy", fuzzy)):
        median, low, high = median_interval(values)
        print(f"held-out {name:<8} median net {median:6.1f}  95% CI [{low:.1f}, {high:.1f}]")
    print(f"weights {dict(zip(FEATURES, result['weights'], strict=True))}")
    print(f"saved to {args.out} in {result['wall_s']:.0f} s")


if __name__ == "__main__":
    main()

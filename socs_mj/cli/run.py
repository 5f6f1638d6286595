"""The commands on single scenarios: `socs run` (one episode), `socs plot-fuzzy` and
`socs list`."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from socs_mj.cli.errors import InputError
from socs_mj.config import load_scenario, parse_override, resolve_scenario, scenario_names

SUMMARY_KEYS = (
    "scenario",
    "seed",
    "reached_goal",
    "finish_time_s",
    "robots_used",
    "particles_total",
    "particles_collected",
    "particles_delivered",
    "gain",
    "penalty",
    "net_score",
    "temporary_goals",
    "path_length_m",
    "exploit_switch_time_s",
)


def cmd_run(args) -> int:
    """One episode; --seed and --out are checked first, so bad input costs no run."""
    overrides = dict(parse_override(text) for text in args.overrides)
    scenario = load_scenario(args.scenario, overrides or None)
    seed = scenario.seed if args.seed is None else args.seed
    if seed < 0:
        raise InputError("socs run: --seed: must be >= 0")
    out = args.out or Path("runs") / f"{scenario.name}-{seed}"
    if out.exists() and not out.is_dir():
        raise InputError(f"socs run: --out: {out} exists and is not a directory")
    from socs_mj.analysis.plots import RunPicture, draw_run
    from socs_mj.env.rollout import run_episode

    out.mkdir(parents=True, exist_ok=True)
    logger = None
    if not args.no_log:
        from socs_mj.io.log import LogWriter

        logger = LogWriter(out / "run.mcap", scenario, seed, overrides)
    result = run_episode(
        scenario,
        seed,
        progress=not args.no_progress and sys.stderr.isatty(),
        observer=logger,
    )
    (out / "summary.json").write_text(json.dumps(result.summary, indent=2) + "\n")
    draw_run(RunPicture.of_run(result), out / "run.png")
    written = [out / "summary.json", out / "run.png"] + ([] if args.no_log else [out / "run.mcap"])
    if args.json:
        print(json.dumps(result.summary))
    else:
        _print_summary(result.summary, written)
    if result.interrupted:
        print(f"socs run: interrupted at t={result.summary['finish_time_s']} s", file=sys.stderr)
        return 130
    return 0


def _print_summary(summary: dict, written: list[Path]) -> None:
    """Aligned, in a fixed key order, so runs can be compared by eye."""
    width = max(len(key) for key in SUMMARY_KEYS)
    for key in SUMMARY_KEYS:
        print(f"{key:<{width}}  {summary[key]}")
    print(f"{'written':<{width}}  {', '.join(str(path) for path in written)}")


def cmd_plot_fuzzy(args) -> int:
    """Figure 7 for the scenario as overridden, to see what --set does to the supervisor."""
    from socs_mj.analysis.fuzzyplot import draw_membership

    overrides = dict(parse_override(text) for text in args.overrides)
    scenario = load_scenario(args.scenario, overrides or None)
    draw_membership(scenario, args.out)
    print(f"written  {args.out}")
    return 0


def cmd_list(args) -> int:
    """Each bundled scenario with the description it carries itself."""
    for name in scenario_names():
        scenario = load_scenario(resolve_scenario(name))
        print(f"{name:<20} {scenario.description}")
    return 0

"""`socs`: run SOCS scenarios from the command line.

Bad input (a broken scenario, an impossible parameter) ends with one line on
stderr naming what is wrong, and exit code 2; nothing already written is touched.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")

from socs_mj.config import (
    ScenarioError,
    load_scenario,
    parse_override,
    resolve_scenario,
    scenario_names,
)

DEFAULT_SCENARIO = "paper_fig8"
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


class InputError(Exception):
    """Bad input from the user: reported in one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):
        raise InputError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="socs", description="Simultaneous Object Collecting and Shepherding on MuJoCo."
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser(
        "run",
        help="run one episode without a viewer and summarise it",
        description="Run one episode of a scenario (default paper_fig8) without a viewer; "
        "print its summary and write summary.json and run.png.",
    )
    run.add_argument(
        "scenario",
        nargs="?",
        default=DEFAULT_SCENARIO,
        help="bundled scenario name (see `socs list`) or path to a TOML file",
    )
    run.add_argument("--seed", type=int, help="episode seed (default: the scenario's `seed`)")
    run.add_argument("--out", type=Path, help="output directory (default runs/<scenario>-<seed>/)")
    run.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario key, e.g. --set supervisor.alpha=0.3 (repeatable)",
    )
    run.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    run.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    run.add_argument("--no-log", action="store_true", help="do not write the MCAP log run.mcap")
    run.set_defaults(handler=cmd_run)
    replay = sub.add_parser(
        "replay",
        help="rebuild a run's summary, pictures and video from its MCAP log",
        description="Read a run.mcap written by `socs run` (a cut-short log of a killed run "
        "too) and print the run's summary; optionally draw it, film it or re-simulate it.",
    )
    replay.add_argument("log", type=Path, help="run.mcap written by `socs run`")
    replay.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    replay.add_argument("--plot", type=Path, metavar="PNG", help="draw the Figure-9 picture")
    replay.add_argument(
        "--timeseries", type=Path, metavar="PNG", help="plot Q, D, D_C, FD and the behaviour"
    )
    replay.add_argument(
        "--video", type=Path, metavar="MP4", help="render the episode (top and chase cameras)"
    )
    replay.add_argument(
        "--fps", type=float, default=30.0, help="video frames per second (default 30)"
    )
    replay.add_argument(
        "--verify",
        action="store_true",
        help="re-simulate from the attached scenario and seed; check the trajectory is identical",
    )
    replay.add_argument(
        "--repair", type=Path, metavar="MCAP", help="write the readable part as a valid MCAP file"
    )
    replay.set_defaults(handler=cmd_replay)
    fuzzy = sub.add_parser(
        "plot-fuzzy",
        help="draw the fuzzy supervisor's membership functions (Figure 7)",
        description="Draw the membership functions of the supervisor's three inputs for a "
        "scenario's parameters, as in the paper's Figure 7.",
    )
    fuzzy.add_argument(
        "scenario",
        nargs="?",
        default=DEFAULT_SCENARIO,
        help="bundled scenario name or path to a TOML file",
    )
    fuzzy.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario key (repeatable)",
    )
    fuzzy.add_argument(
        "--out", type=Path, default=Path("fuzzy.png"), help="PNG to write (default fuzzy.png)"
    )
    fuzzy.set_defaults(handler=cmd_plot_fuzzy)
    compare = sub.add_parser(
        "compare",
        help="the online model against the offline TSP baseline (the paper's Table 2)",
        description="Run the online model and the offline TSP baseline on the same "
        "workspaces and seeds; print a Table-2 style table of medians and interquartile "
        "ranges; with --out write compare.csv, compare.md and compare.png.",
    )
    compare.add_argument(
        "scenarios", nargs="+", metavar="SCENARIO", help="bundled scenario names or TOML paths"
    )
    compare.add_argument(
        "--sites",
        type=int,
        nargs="+",
        default=[],
        metavar="K",
        help="TSP sites: one count for all scenarios or one per scenario, in order "
        "(default: each scenario's number of particle clusters)",
    )
    _add_batch_options(compare)
    compare.set_defaults(handler=cmd_compare)
    sweep = sub.add_parser(
        "sweep",
        help="run a scenario over many seeds and a grid of parameter values",
        description="Run every combination of the --set values over the seeds; print "
        "median, interquartile range and a bootstrap 95% confidence interval of the mean "
        "per grid point; with --out write runs.csv (one row per run) and stats.csv/.md.",
    )
    sweep.add_argument(
        "scenario", metavar="SCENARIO", help="bundled scenario name or path to a TOML file"
    )
    sweep.add_argument(
        "--set",
        dest="grid",
        action="append",
        default=[],
        metavar="KEY=V1,V2",
        help="values to sweep for a scenario key, e.g. --set supervisor.alpha=0.3,0.5 "
        "(repeatable: the grid is every combination)",
    )
    _add_batch_options(sweep)
    sweep.set_defaults(handler=cmd_sweep)
    listing = sub.add_parser(
        "list",
        help="list the bundled scenarios",
        description="List the bundled scenarios with their descriptions.",
    )
    listing.set_defaults(handler=cmd_list)
    return parser


def _add_batch_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--seeds", default="0-9", help="seeds: a range 0-9, a list 0,3,5 or both (default 0-9)"
    )
    parser.add_argument("--out", type=Path, metavar="DIR", help="directory to write results in")
    parser.add_argument(
        "--jobs", type=int, default=1, help="parallel runs on this machine (default 1)"
    )
    parser.add_argument(
        "--backend",
        choices=("loky", "dask"),
        default="loky",
        help="loky: processes on this machine; dask: a Dask distributed cluster (--scheduler)",
    )
    parser.add_argument(
        "--scheduler", metavar="ADDRESS", help="Dask scheduler address, e.g. tcp://host:8786"
    )
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def _batch_settings(args) -> dict:
    """Seeds and execution options of `compare` and `sweep`, checked before any run."""
    from socs_mj.analysis.sweep import parse_seeds

    name = f"socs {args.command}"
    try:
        seeds = parse_seeds(args.seeds)
    except ValueError as error:
        raise InputError(f"{name}: --seeds: {error}") from None
    if args.jobs < 1:
        raise InputError(f"{name}: --jobs: must be at least 1")
    if args.backend == "dask" and not args.scheduler:
        raise InputError(f"{name}: --backend dask needs --scheduler ADDRESS")
    if args.scheduler and args.backend != "dask":
        raise InputError(f"{name}: --scheduler needs --backend dask")
    if args.out is not None and args.out.exists() and not args.out.is_dir():
        raise InputError(f"{name}: --out: {args.out} exists and is not a directory")
    return {
        "seeds": seeds,
        "jobs": args.jobs,
        "backend": args.backend,
        "scheduler": args.scheduler,
        "progress": not args.no_progress and sys.stderr.isatty(),
    }


def _execute(name: str, runs, settings: dict) -> list[dict]:
    from socs_mj.analysis.sweep import execute

    options = {k: v for k, v in settings.items() if k != "seeds"}
    try:
        return execute(runs, **options)
    except OSError as error:  # the Dask scheduler cannot be reached
        raise InputError(f"{name}: --scheduler {settings['scheduler']}: {error}") from None


def cmd_compare(args) -> int:
    from socs_mj.analysis.compare import TABLE_COLUMNS, comparison_runs, table_rows, write_outputs
    from socs_mj.analysis.sweep import markdown_table

    settings = _batch_settings(args)
    scenarios = [load_scenario(name) for name in args.scenarios]
    try:
        runs = comparison_runs(scenarios, args.sites, settings["seeds"])
    except ValueError as error:
        raise InputError(f"socs compare: {error}") from None
    rows = _execute("socs compare", runs, settings)
    table = table_rows(rows)
    print(markdown_table(table, TABLE_COLUMNS), end="")
    if args.out is not None:
        written = write_outputs(args.out, rows, table)
        print(f"written  {', '.join(str(path) for path in written)}")
    return 0


def cmd_sweep(args) -> int:
    from socs_mj.analysis.sweep import (
        STAT_KEYS,
        group_stats,
        markdown_table,
        parse_grid,
        sweep_runs,
        sweep_tables,
        write_csv,
    )

    settings = _batch_settings(args)
    try:
        grid = parse_grid(args.grid)
    except ValueError as error:
        raise InputError(f"socs sweep: {error}") from None
    runs = sweep_runs(args.scenario, settings["seeds"], grid)
    rows, columns = sweep_tables(runs, _execute("socs sweep", runs, settings))
    swept = [key for key, _ in grid]
    stats = group_stats(rows, swept, STAT_KEYS)
    stat_columns = [*swept, "metric", "n", "median", "q1", "q3", "mean", "ci_low", "ci_high"]
    print(markdown_table(stats, stat_columns), end="")
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        written = [args.out / name for name in ("runs.csv", "stats.csv", "stats.md")]
        write_csv(written[0], rows, columns)
        write_csv(written[1], stats, stat_columns)
        written[2].write_text(markdown_table(stats, stat_columns))
        print(f"written  {', '.join(str(path) for path in written)}")
    return 0


def cmd_run(args) -> int:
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
    width = max(len(key) for key in SUMMARY_KEYS)
    for key in SUMMARY_KEYS:
        print(f"{key:<{width}}  {summary[key]}")
    print(f"{'written':<{width}}  {', '.join(str(path) for path in written)}")


def cmd_replay(args) -> int:
    from socs_mj.io.log import LogError

    if not args.fps > 0:
        raise InputError("socs replay: --fps: must be > 0")
    try:
        return _replay(args)
    except LogError as error:
        raise InputError(f"socs replay: {error}") from None


def _replay(args) -> int:
    """The `socs replay` command on a readable log."""
    from socs_mj.analysis.plots import RunPicture, draw_run, draw_timeseries
    from socs_mj.io.log import read_log, salvage
    from socs_mj.io.replay import log_summary, replayed_run, verify

    log = read_log(args.log)
    if not log.complete:
        last = f"{log.times[-1]:.1f}" if log.ticks else "0"
        print(
            f"socs replay: {args.log} was cut short ({log.error or 'no index'}); salvaged "
            f"{log.ticks} ticks up to t = {last} s",
            file=sys.stderr,
        )
    result = log_summary(log)
    if args.repair:
        kept = salvage(args.log, args.repair)
        print(f"socs replay: wrote {args.repair} ({kept} messages)", file=sys.stderr)
    if args.plot:
        draw_run(RunPicture.of_run(replayed_run(log)), args.plot)
    if args.timeseries:
        draw_timeseries(log, args.timeseries)
    if args.video:
        from socs_mj.io.render import RenderUnavailable, render_video

        try:
            stats = render_video(log, args.video, fps=args.fps)
        except RenderUnavailable as err:
            print(f"socs replay: --video: {err}", file=sys.stderr)
            return 1
        print(
            f"socs replay: wrote {args.video}: {stats['frames']} frames in {stats['wall_s']:.1f} s "
            f"({stats['frames_per_s']:.0f} frames/s)",
            file=sys.stderr,
        )
    status = 0
    if args.verify:
        same, why = verify(log)
        print(f"socs replay: verify {'passed' if same else 'FAILED'}: {why}", file=sys.stderr)
        status = 0 if same else 1
    if args.json:
        print(json.dumps(result))
    else:
        width = max(len(key) for key in result)
        for key, value in result.items():
            print(f"{key:<{width}}  {value}")
    return status


def cmd_plot_fuzzy(args) -> int:
    from socs_mj.analysis.fuzzyplot import draw_membership

    overrides = dict(parse_override(text) for text in args.overrides)
    scenario = load_scenario(args.scenario, overrides or None)
    draw_membership(scenario, args.out)
    print(f"written  {args.out}")
    return 0


def cmd_list(args) -> int:
    for name in scenario_names():
        scenario = load_scenario(resolve_scenario(name))
        print(f"{name:<20} {scenario.description}")
    return 0


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return args.handler(args)
    except (InputError, ScenarioError) as error:
        print(str(error).splitlines()[0] if str(error) else type(error).__name__, file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("socs: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

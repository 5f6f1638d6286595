"""The `socs` argument parser: one builder per subcommand, composed by build_parser().

The handlers it names import their heavy modules lazily, so `socs --help` stays fast."""

from __future__ import annotations

import argparse
from pathlib import Path

from socs_mj.analysis.workspaces.families import FAMILIES
from socs_mj.cli.batch import cmd_compare, cmd_sweep
from socs_mj.cli.errors import InputError
from socs_mj.cli.generate import cmd_generate
from socs_mj.cli.replay import cmd_replay
from socs_mj.cli.run import cmd_list, cmd_plot_fuzzy, cmd_run

DEFAULT_SCENARIO = "paper_fig8"


class _Parser(argparse.ArgumentParser):
    """Usage errors become InputError, so they end like all bad input: one line, exit 2."""

    def error(self, message: str):
        raise InputError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    """The whole parser; each subcommand sets `args.handler` to the command that runs it."""
    parser = _Parser(
        prog="socs", description="Simultaneous Object Collecting and Shepherding on MuJoCo."
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    builders = (add_run, add_replay, add_plot_fuzzy, add_compare, add_sweep, add_list, add_generate)
    for add in builders:
        add(sub)
    return parser


def add_run(sub) -> None:
    """`socs run`: one episode without a viewer, at the scenario's seed unless --seed."""
    parser = sub.add_parser(
        "run",
        help="run one episode without a viewer and summarise it",
        description="Run one episode of a scenario (default paper_fig8) without a viewer; "
        "print its summary and write summary.json and run.png.",
    )
    _add_scenario(parser, "bundled scenario name (see `socs list`) or path to a TOML file")
    parser.add_argument("--seed", type=int, help="episode seed (default: the scenario's `seed`)")
    parser.add_argument(
        "--out", type=Path, help="output directory (default runs/<scenario>-<seed>/)"
    )
    add_overrides(parser, "override a scenario key, e.g. --set supervisor.alpha=0.3 (repeatable)")
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    parser.add_argument("--no-log", action="store_true", help="do not write the MCAP log run.mcap")
    parser.add_argument(
        "--control",
        choices=("auto", "supervisor"),
        default="auto",
        help="auto: the built-in model decides; supervisor: --policy decides when to exploit "
        "and which temporary goal to take (default auto)",
    )
    parser.add_argument(
        "--policy",
        metavar="MODULE:FACTORY",
        help="the supervisor policy: FACTORY(env) in MODULE (importable, or a module in the "
        "current folder) makes a callable from each dm_env TimeStep to the action "
        "(default with --control supervisor: the scenario's own supervisor)",
    )
    parser.add_argument(
        "--live",
        action="store_true",
        help="serve the log's topics over the Foxglove WebSocket protocol while the run runs "
        "(in the Foxglove app: Open connection, ws://127.0.0.1:PORT)",
    )
    parser.add_argument(
        "--port", type=int, default=8765, help="the --live server's port (default 8765)"
    )
    parser.set_defaults(handler=cmd_run)


def add_replay(sub) -> None:
    """`socs replay`: what a run wrote, rebuilt from its log alone."""
    parser = sub.add_parser(
        "replay",
        help="rebuild a run's summary, pictures and video from its MCAP log",
        description="Read a run.mcap written by `socs run` (a cut-short log of a killed run "
        "too) and print the run's summary; optionally draw it, film it or re-simulate it.",
    )
    parser.add_argument("log", type=Path, help="run.mcap written by `socs run`")
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    parser.add_argument("--plot", type=Path, metavar="PNG", help="draw the Figure-9 picture")
    parser.add_argument(
        "--timeseries", type=Path, metavar="PNG", help="plot Q, D, D_C, FD and the behaviour"
    )
    parser.add_argument(
        "--video", type=Path, metavar="MP4", help="render the episode (top and chase cameras)"
    )
    parser.add_argument(
        "--fps", type=float, default=30.0, help="video frames per second (default 30)"
    )
    parser.add_argument(
        "--verify",
        action="store_true",
        help="re-simulate from the attached scenario and seed; check the trajectory is identical",
    )
    parser.add_argument(
        "--repair", type=Path, metavar="MCAP", help="write the readable part as a valid MCAP file"
    )
    parser.set_defaults(handler=cmd_replay)


def add_plot_fuzzy(sub) -> None:
    """`socs plot-fuzzy`: Figure 7, to see a scenario's supervisor parameters."""
    parser = sub.add_parser(
        "plot-fuzzy",
        help="draw the fuzzy supervisor's membership functions (Figure 7)",
        description="Draw the membership functions of the supervisor's three inputs for a "
        "scenario's parameters, as in the paper's Figure 7.",
    )
    _add_scenario(parser, "bundled scenario name or path to a TOML file")
    add_overrides(parser, "override a scenario key (repeatable)")
    parser.add_argument(
        "--out", type=Path, default=Path("fuzzy.png"), help="PNG to write (default fuzzy.png)"
    )
    parser.set_defaults(handler=cmd_plot_fuzzy)


def add_compare(sub) -> None:
    """`socs compare`: Table 2, the online model against the TSP baseline."""
    parser = sub.add_parser(
        "compare",
        help="the online model against the offline TSP baseline (the paper's Table 2)",
        description="Run the online model and the offline TSP baseline on the same "
        "workspaces and seeds; print a Table-2 style table of medians and interquartile "
        "ranges; with --out write compare.csv, compare.md and compare.png.",
    )
    parser.add_argument(
        "scenarios", nargs="+", metavar="SCENARIO", help="bundled scenario names or TOML paths"
    )
    sites = "TSP sites: one count for all scenarios or one per scenario, in order "
    sites += "(default: each scenario's number of particle clusters)"
    parser.add_argument("--sites", type=int, nargs="+", default=[], metavar="K", help=sites)
    _add_batch_options(parser, cmd_compare)


def add_sweep(sub) -> None:
    """`socs sweep`: its --set takes a list of values per key, an axis of the grid."""
    parser = sub.add_parser(
        "sweep",
        help="run a scenario over many seeds and a grid of parameter values",
        description="Run every combination of the --set values over the seeds; print "
        "median, interquartile range and a bootstrap 95% confidence interval of the mean "
        "per grid point; with --out write runs.csv (one row per run) and stats.csv/.md.",
    )
    parser.add_argument(
        "scenario", metavar="SCENARIO", help="bundled scenario name or path to a TOML file"
    )
    axis = "values to sweep for a scenario key, e.g. --set supervisor.alpha=0.3,0.5 "
    axis += "(repeatable: the grid is every combination)"
    parser.add_argument(
        "--set", dest="grid", action="append", default=[], metavar="KEY=V1,V2", help=axis
    )
    _add_batch_options(parser, cmd_sweep)


def add_list(sub) -> None:
    """`socs list`: the names that the scenario arguments accept."""
    parser = sub.add_parser(
        "list",
        help="list the bundled scenarios",
        description="List the bundled scenarios with their descriptions.",
    )
    parser.set_defaults(handler=cmd_list)


def add_generate(sub) -> None:
    """`socs generate`: a random, solvable workspace of a family, the same for the same seed."""
    families = "\n".join(f"  {name:<10} {f.summary}" for name, f in FAMILIES.items())
    parser = sub.add_parser(
        "generate",
        help="write a random, solvable workspace of a family as a scenario file",
        description="Write workspace SEED of FAMILY as a commented scenario TOML file:\n"
        "geometry, robots, particles, depot, goal and T_max only, so every controller\n"
        "key keeps its default. The same family and seed always write the same file.",
        epilog=f"families (ranges: socs generate --list):\n{families}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("family", nargs="?", metavar="FAMILY", help="workspace family, see below")
    parser.add_argument("--seed", type=int, default=0, help="workspace seed (default 0)")
    add_overrides(parser, "set a key in the written file, e.g. --set robots.count=20 (repeatable)")
    parser.add_argument(
        "--out", type=Path, metavar="FILE.toml", help="file to write (default: print the text)"
    )
    parser.add_argument("--list", action="store_true", help="list the families and their ranges")
    parser.set_defaults(handler=cmd_generate)


def _add_scenario(parser: argparse.ArgumentParser, help_text: str) -> None:
    """The optional scenario of `run` and `plot-fuzzy`: one name, paper_fig8 if none."""
    parser.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO, help=help_text)


def add_overrides(parser: argparse.ArgumentParser, help_text: str) -> None:
    """`--set KEY=VALUE` of `run`, `plot-fuzzy` and `generate`; `sweep`'s takes lists instead."""
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help=help_text,
    )


def _add_batch_options(parser: argparse.ArgumentParser, handler) -> None:
    """Seeds and execution options that `compare` and `sweep` share, and the handler."""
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
    parser.set_defaults(handler=handler)

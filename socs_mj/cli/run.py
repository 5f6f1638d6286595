"""The commands on single scenarios: `socs run` (one episode), `socs plot-fuzzy` and
`socs list`."""

from __future__ import annotations

import contextlib
import json
import sys
from pathlib import Path

from socs_mj.cli.errors import InputError
from socs_mj.cli.outputs import output_file, output_folder, written_atomically
from socs_mj.cli.signals import STOP
from socs_mj.config import load_scenario, parse_override, resolve_scenario, scenario_names
from socs_mj.config.limits import is_plain_name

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
RUN_FILES = ("summary.json", "run.png", "run.mcap")


def cmd_run(args) -> int:
    """One episode; the scenario, --seed and --out are checked first, so bad input costs
    no run. The run's files are written aside and moved into --out together once all
    are complete: a run that fails leaves the folder as it was. A run that ends early
    (signal or physics fault) puts its files into a subfolder `interrupted/` or
    `faulted/` when --out holds an earlier run's results, which it must not replace.
    """
    overrides = dict(parse_override(text) for text in args.overrides)
    scenario = load_scenario(args.scenario, overrides or None)
    seed = scenario.seed if args.seed is None else args.seed
    if seed < 0:
        raise InputError("socs run: --seed: must be >= 0")
    policy = _policy(args)
    if args.live and args.no_log:
        raise InputError("socs run: --live: serves the log's topics; it cannot go with --no-log")
    out = args.out or _default_folder(scenario.name, seed)
    from socs_mj.env.task import initial_particles

    start = initial_particles(scenario, seed)  # a cluster that cannot be laid out is bad input
    with _live(args) as live, output_folder(out, "socs run: --out") as outputs:
        print(_loaded(scenario, seed), file=sys.stderr)
        _warn_unreachable(scenario, start)
        log = outputs.path("run.mcap")
        result = _simulate(scenario, seed, overrides, log, args, (policy, live))
        written = _write_results(result, outputs)
    if args.json:
        print(json.dumps(result.summary))
    else:
        _print_summary(result.summary, written)
    return _exit_status(result, written)


def _policy(args):
    """The --policy factory, imported before anything runs, so a wrong name costs no run."""
    if args.policy is None:
        return None
    if args.control == "auto":
        raise InputError("socs run: --policy: needs --control supervisor")
    from socs_mj.cli.policy import import_factory

    return import_factory(args.policy, "socs run: --policy")


def _default_folder(name: str, seed: int) -> Path:
    """runs/<name>-<seed>/, for a name that is safe in a path (the loader ensures it)."""
    if not is_plain_name(name):
        raise InputError(f"socs run: scenario name {name!r} cannot name a folder; give --out")
    return Path("runs") / f"{name}-{seed}"


def _loaded(scenario, seed: int) -> str:
    """One line of what was loaded, so a file that lost its obstacles shows it at once."""
    size = " x ".join(f"{s:g}" for s in scenario.arena.size)
    robots = scenario.robots
    first = "auto" if robots.initial is None else robots.initial
    counts = ", ".join(
        _count(k, what)
        for k, what in (
            (robots.count, "robot"),
            (len(scenario.obstacles), "obstacle"),
            (scenario.particles_total, "particle"),
        )
    )
    return (
        f"socs run: {scenario.name} ({scenario.source}): arena {size} m, {counts}; "
        f"{first} robots leave first; seed {seed}"
    )


def _warn_unreachable(scenario, start) -> None:
    """One warning line for the particles no robot can reach (the summary counts them):
    the run goes on, but they cannot be delivered."""
    from socs_mj.config.reach import unreachable_particles

    unreachable = int(unreachable_particles(scenario, start).sum())
    if unreachable:
        print(
            f"socs run: warning: {_count(unreachable, 'particle')} of "
            f"{scenario.particles_total} lie where no robot can reach (walled off, or in "
            "gaps narrower than a robot)",
            file=sys.stderr,
        )


def _count(k: int, what: str) -> str:
    return f"{k} {what}" + ("" if k == 1 else "s")


def _simulate(scenario, seed: int, overrides: dict, log_path: Path, args, outside):
    """The episode, logged unless --no-log, live too with --live; a signal stops it after
    its current tick (its current supervisor period with --control supervisor).
    `outside` is (the --policy factory or None, the live view or None)."""
    policy, live = outside
    from socs_mj.env.rollout import run_episode

    logger = None
    if not args.no_log:
        from socs_mj.io.log import LogWriter

        logger = LogWriter(log_path, scenario, seed, overrides, mirror=live)
    with STOP.deferred_to_tick():
        return run_episode(
            scenario,
            seed,
            progress=not args.no_progress and sys.stderr.isatty(),
            observer=logger,
            stop=STOP,
            control=args.control,
            policy=policy,
        )


@contextlib.contextmanager
def _live(args):
    """The --live server for the run's duration, or None; a port it cannot take is bad
    input."""
    if not args.live:
        yield None
        return
    from socs_mj.io.live import LiveView

    try:
        live = LiveView(args.port)
    except Exception as error:  # foxglove raises its own error for a port in use
        raise InputError(f"socs run: --port: cannot serve on {args.port}: {error}") from error
    print(
        f"socs run: live at ws://127.0.0.1:{live.port} (Foxglove: Open connection)", file=sys.stderr
    )
    try:
        yield live
    finally:
        live.close()


def _write_results(result, outputs) -> list[Path]:
    """summary.json and run.png beside the staged log, then all moved into place."""
    from socs_mj.analysis.plots import RunPicture, draw_run

    outputs.path("summary.json").write_text(json.dumps(result.summary, indent=2) + "\n")
    draw_run(RunPicture.of_run(result), outputs.path("run.png"))
    subfolder = None
    if (result.interrupted or result.fault or result.policy_error) and outputs.holds_results(
        RUN_FILES
    ):
        subfolder = "interrupted" if result.interrupted else "faulted"
    return outputs.commit(subfolder, replaces=RUN_FILES)


def _exit_status(result, written: list[Path]) -> int:
    """0, or why the run is no result: interrupted (128 + signal), its policy failed (2,
    as bad input does) or faulted (1)."""
    where = written[0].parent
    if result.policy_error:
        t = result.summary["finish_time_s"]
        print(
            f"socs run: --policy: {result.policy_error} (at t={t} s); its files are in {where}",
            file=sys.stderr,
        )
        return 2
    if result.interrupted:
        t = result.summary["finish_time_s"]
        print(f"socs run: interrupted at t={t} s; its files are in {where}", file=sys.stderr)
        return STOP.exit_code
    if result.fault:
        print(f"socs run: fault: {result.fault}; its summary is in {where}", file=sys.stderr)
        return 1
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
    target = output_file(args.out, "socs plot-fuzzy: --out", "fuzzy.png")
    with written_atomically(target, "fuzzy.png") as path:
        draw_membership(scenario, path)
    print(f"written  {target}")
    return 0


def cmd_list(args) -> int:
    """Each bundled scenario with the description it carries itself."""
    for name in scenario_names():
        scenario = load_scenario(resolve_scenario(name))
        print(f"{name:<20} {scenario.description}")
    return 0

"""The commands that run many episodes: `socs compare` (online model against the TSP
baseline) and `socs sweep` (seeds times a parameter grid)."""

from __future__ import annotations

import contextlib
import sys

from socs_mj.cli.errors import InputError
from socs_mj.cli.outputs import output_folder
from socs_mj.config import load_scenario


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
    return {
        "seeds": seeds,
        "jobs": args.jobs,
        "backend": args.backend,
        "scheduler": args.scheduler,
        "progress": not args.no_progress and sys.stderr.isatty(),
    }


def _execute(name: str, runs, settings: dict) -> list[dict]:
    """Runs the batch; an unreachable Dask scheduler is bad input, not a crash."""
    from socs_mj.analysis.sweep import execute

    options = {k: v for k, v in settings.items() if k != "seeds"}
    try:
        return execute(runs, **options)
    except OSError as error:  # the Dask scheduler cannot be reached
        raise InputError(f"{name}: --scheduler {settings['scheduler']}: {error}") from None


def cmd_compare(args) -> int:
    """Every scenario is loaded and every option checked before the first run."""
    from socs_mj.analysis.compare import TABLE_COLUMNS, comparison_runs, table_rows, write_outputs
    from socs_mj.analysis.sweep import markdown_table

    settings = _batch_settings(args)
    scenarios = [load_scenario(name) for name in args.scenarios]
    try:
        runs = comparison_runs(scenarios, args.sites, settings["seeds"])
    except ValueError as error:
        raise InputError(f"socs compare: {error}") from None
    with _outputs(args, "socs compare") as outputs:
        rows = _execute("socs compare", runs, settings)
        table = table_rows(rows)
        if outputs is not None:
            write_outputs(outputs.staging, rows, table)
            written = outputs.commit()
    print(markdown_table(table, TABLE_COLUMNS), end="")
    if outputs is not None:
        print(f"written  {', '.join(str(path) for path in written)}")
    return 0


def cmd_sweep(args) -> int:
    """The grid is parsed before the first run, so a typo costs no runs."""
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
    with _outputs(args, "socs sweep") as outputs:
        rows, columns = sweep_tables(runs, _execute("socs sweep", runs, settings))
        swept = [key for key, _ in grid]
        stats = group_stats(rows, swept, STAT_KEYS)
        stat_columns = [*swept, "metric", "n", "median", "q1", "q3", "mean", "ci_low", "ci_high"]
        if outputs is not None:
            write_csv(outputs.path("runs.csv"), rows, columns)
            write_csv(outputs.path("stats.csv"), stats, stat_columns)
            outputs.path("stats.md").write_text(markdown_table(stats, stat_columns))
            written = outputs.commit()
    print(markdown_table(stats, stat_columns), end="")
    if outputs is not None:
        print(f"written  {', '.join(str(path) for path in written)}")
    return 0


def _outputs(args, name: str):
    """The --out folder, checked and staged before the first run; None without --out."""
    if args.out is None:
        return contextlib.nullcontext()
    return output_folder(args.out, f"{name}: --out")

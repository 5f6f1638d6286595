"""Many episodes at once: seed ranges, parameter grids, parallel backends, statistics.

Every run is one (scenario, seed, model) episode and returns one row. Runs are
independent and each is fixed by its own seed, so their rows cannot depend on the
order they run in, on the number of jobs or on the backend: joblib in this process
(`jobs=1`), joblib's process pool (loky), or a Dask distributed cluster through
joblib's Dask backend (`backend="dask"`, `scheduler` its address). Rows come back
in the order the runs were given.

Statistics over a group of runs: median, interquartile range and a percentile
bootstrap confidence interval of the mean (BOOTSTRAP_RESAMPLES resamples from a
fixed seed, so the same rows always give the same table).
"""

from __future__ import annotations

import csv
import itertools
import json
import re
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed, parallel_config
from tqdm import tqdm

from socs_mj.analysis.baselines import tsp as baseline_tsp
from socs_mj.config import Scenario, load_scenario, parse_override
from socs_mj.core.memory import return_freed_memory
from socs_mj.core.text import shown
from socs_mj.env.rollout import RunResult, run_episode

BACKENDS = ("loky", "dask")
CONNECT_TIMEOUT = "10s"  # to reach a Dask scheduler before giving up
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 20120601
CONFIDENCE = 0.95
STAT_KEYS = (
    "particles_collected",
    "particles_delivered",
    "net_score",
    "finish_time_s",
    "path_length_m",
    "temporary_goals",
    "robots_used",
)
_SEED_PART = re.compile(r"(\d+)(?:-(\d+))?")
MAX_SEEDS = 1_000_000
MAX_SEED_TEXT = 200  # characters of one seed or range: far past 2**256, far below int()'s limit


@dataclass(frozen=True)
class Run:
    """One episode to run: a scenario (overrides applied), a seed and a model."""

    scenario: Scenario
    seed: int
    model: str = "online"  # "online" or "tsp"
    sites: int | None = None  # sites of the offline baseline; counted for both models
    values: tuple[tuple[str, object], ...] = field(default=())  # swept key/value pairs


def parse_seeds(text: str) -> list[int]:
    """'0-9', '0,3,5' or a mix ('0-4,10') as a list of distinct seeds, in order.

    The count is checked before any range is laid out, so '0-99999999999' is refused
    at once instead of filling the memory.
    """
    ranges = [_seed_range(part.strip()) for part in text.split(",")]
    count = sum(len(r) for r in ranges)
    if count > MAX_SEEDS:
        raise ValueError(f"{count} seeds; at most {MAX_SEEDS}")
    seeds = [seed for r in ranges for seed in r]
    seen: set[int] = set()
    for seed in seeds:
        if seed in seen:
            raise ValueError(f"seed {seed} is given twice")
        seen.add(seed)
    return seeds


def _seed_range(part: str) -> range:
    """'4' or '0-9' as a range of seeds."""
    match = _SEED_PART.fullmatch(part) if len(part) <= MAX_SEED_TEXT else None
    if not match:
        raise ValueError(f"{shown(part)!r} is not a seed or a range like 0-9")
    lo, hi = int(match[1]), int(match[2] if match[2] is not None else match[1])
    if hi < lo:
        raise ValueError(f"range {part} runs backwards")
    return range(lo, hi + 1)


def parse_grid(texts: Sequence[str]) -> list[tuple[str, list[object]]]:
    """['supervisor.alpha=0.3,0.5'] -> [('supervisor.alpha', [0.3, 0.5])].

    Values are split at commas outside brackets, quotes and braces, so an array
    value ('depot.center=[1,2],[3,4]') stays whole; each is read as an override is.
    """
    grid: list[tuple[str, list[object]]] = []
    for text in texts:
        key, sep, values = text.partition("=")
        key = key.strip()
        if not sep:
            raise ValueError(f"--set {text}: expected key=v1,v2,...")
        if key in (k for k, _ in grid):
            raise ValueError(f"--set {key}: given twice; list its values once")
        grid.append((key, [parse_override(f"{key}={v}")[1] for v in _split_values(values)]))
    return grid


def _split_values(text: str) -> list[str]:
    parts, depth, quote, start = [], 0, "", 0
    for i, char in enumerate(text):
        if quote:
            quote = "" if char == quote else quote
        elif char in "\"'":
            quote = char
        elif char in "[{":
            depth += 1
        elif char in "]}":
            depth -= 1
        elif char == "," and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    parts.append(text[start:])
    return [part.strip() for part in parts]


def grid_points(grid: Sequence[tuple[str, list[object]]]) -> list[tuple[tuple[str, object], ...]]:
    """Every combination of the swept values, the first key varying slowest."""
    keys = [key for key, _ in grid]
    return [
        tuple(zip(keys, combo, strict=True)) for combo in itertools.product(*(v for _, v in grid))
    ]


def sweep_runs(name_or_path: str, seeds: Sequence[int], grid) -> list[Run]:
    """The runs of a sweep, every grid point validated before anything runs."""
    runs = []
    for point in grid_points(grid):
        scenario = load_scenario(name_or_path, dict(point) or None)
        runs.extend(Run(scenario, seed, values=point) for seed in seeds)
    return runs


# -------------------------------------------------------------------- running
def episode_result(run: Run) -> RunResult:
    """Run one episode with the run's model, and hand its freed memory back."""
    explorer = None  # the controller's own: the online Explorer, or NetExplorer in 3D
    if run.model == "tsp":
        explorer = baseline_tsp.tsp_explorer_factory(run.scenario, run.seed, run.sites)
    result = run_episode(run.scenario, run.seed, explorer_factory=explorer)
    return_freed_memory()  # the episode's model and grids are gone: keep a long sweep flat
    return result


def episode_row(run: Run) -> dict:
    """Run one episode: its summary.json fields, plus sites visited when sites are set."""
    result = episode_result(run)
    row = dict(result.summary)
    row["model"] = run.model
    if run.sites is not None:
        sites = baseline_tsp.offline_sites(run.scenario, run.seed, run.sites)
        radius = baseline_tsp.visit_radius(run.scenario)
        row["sites"] = run.sites
        row["sites_visited"] = baseline_tsp.sites_visited(result.centre_path, sites, radius)
    return row


def execute(
    runs: Sequence[Run],
    jobs: int = 1,
    backend: str = "loky",
    scheduler: str | None = None,
    progress: bool = False,
    work: Callable[[Run], dict] = episode_row,
) -> list[dict]:
    """`work(run)` for every run, in parallel, the rows in the order of `runs`."""
    if backend not in BACKENDS:
        raise ValueError(f"backend {backend!r}: choose one of {', '.join(BACKENDS)}")
    if backend == "dask":
        from distributed import Client

        if not scheduler:
            raise ValueError("the dask backend needs --scheduler ADDRESS")
        with Client(scheduler, timeout=CONNECT_TIMEOUT), parallel_config(backend="dask"):
            return _collect(runs, -1, progress, work)
    if jobs < 1:
        raise ValueError(f"jobs {jobs}: must be at least 1")
    with parallel_config(backend="loky"), warnings.catch_warnings():
        # loky retires a worker whose memory grew past its leak threshold (MuJoCo
        # models and caches of several episodes) and hands its queue to a fresh one;
        # the rows are unaffected, so its warning would only alarm.
        warnings.filterwarnings("ignore", "A worker stopped while some jobs", UserWarning)
        return _collect(runs, jobs, progress, work)


def _collect(runs, jobs: int, progress: bool, work) -> list[dict]:
    rows = Parallel(n_jobs=jobs, return_as="generator")(delayed(work)(run) for run in runs)
    return list(tqdm(rows, total=len(runs), unit="run", disable=not progress, leave=False))


# ----------------------------------------------------------------- statistics
@dataclass(frozen=True)
class Stats:
    n: int
    median: float
    q1: float
    q3: float
    mean: float
    ci_low: float
    ci_high: float


def describe(values: Iterable[float]) -> Stats:
    """Median, quartiles, and a bootstrap CONFIDENCE interval of the mean."""
    x = np.asarray(list(values), dtype=float)
    q1, median, q3 = np.percentile(x, [25, 50, 75])
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    means = x[rng.integers(0, len(x), size=(BOOTSTRAP_RESAMPLES, len(x)))].mean(axis=1)
    tail = 100 * (1 - CONFIDENCE) / 2
    low, high = np.percentile(means, [tail, 100 - tail])
    return Stats(len(x), float(median), float(q1), float(q3), float(x.mean()), low, high)


def group_stats(rows: Sequence[dict], by: Sequence[str], keys: Sequence[str] = STAT_KEYS):
    """One statistics row per group of rows (same values of `by`) and metric."""
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        groups.setdefault(tuple(row[k] for k in by), []).append(row)
    table = []
    for group, members in groups.items():
        for key in keys:
            stats = describe(float(row[key]) for row in members)
            table.append({**dict(zip(by, group, strict=True)), "metric": key, **vars(stats)})
    return table


# --------------------------------------------------------------------- output
def write_csv(path: Path, rows: Sequence[dict], columns: Sequence[str]) -> None:
    """Rows as CSV; lists and tables in a cell are written as JSON."""
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(columns), extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _cell(row.get(k)) for k in columns})


def _cell(value):
    if isinstance(value, list | dict | tuple):
        return json.dumps(value)
    return value


def markdown_table(rows: Sequence[dict], columns: Sequence[str]) -> str:
    """A GitHub-style Markdown table."""
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(_text(row[c]) for c in columns) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _text(value) -> str:
    return f"{value:.3f}".rstrip("0").rstrip(".") if isinstance(value, float) else str(value)


def sweep_tables(runs: Sequence[Run], rows: Sequence[dict]) -> tuple[list[dict], list[str]]:
    """Rows with their swept values in front, and the column order of runs.csv."""
    swept = [key for key, _ in runs[0].values] if runs else []
    merged = [{**dict(run.values), **row} for run, row in zip(runs, rows, strict=True)]
    summary_keys = [key for key in rows[0] if key not in swept] if rows else []
    return merged, swept + summary_keys

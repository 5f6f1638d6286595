"""The online model against the offline TSP baseline, in the shape of the paper's Table 2.

Each workspace runs with both models on the same seeds (socs_mj.analysis.sweep runs them).
A workspace's sites are k-means clusters of its initial particles
(socs_mj.analysis.baselines.tsp); the TSP flock tours them, and both flocks' visits are
counted against them by the same rule.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from socs_mj.analysis.baselines.tsp import check_site_count
from socs_mj.analysis.sweep import Run, describe, markdown_table, write_csv
from socs_mj.config import Scenario

MODELS = ("online", "tsp")
CSV_COLUMNS = (
    "scenario",
    "sites",
    "model",
    "seed",
    "path_length_m",
    "particles_collected",
    "particles_total",
    "sites_visited",
)
TABLE_COLUMNS = (
    "model",
    "scenario",
    "sites",
    "path length (m)",
    "particles collected",
    "sites visited",
)


def comparison_runs(
    scenarios: Sequence[Scenario], sites: Sequence[int], seeds: Sequence[int]
) -> list[Run]:
    """Both models on every (workspace, sites) pair and seed.

    `sites` holds one count for all workspaces or one per workspace, in order;
    none takes each workspace's number of particle clusters.
    """
    counts = list(sites) or [len(s.particles.clusters) for s in scenarios]
    if len(counts) == 1:
        counts *= len(scenarios)
    if len(counts) != len(scenarios):
        raise ValueError(
            f"--sites: give one count or one per scenario ({len(scenarios)}), not {len(counts)}"
        )
    for scenario, k in zip(scenarios, counts, strict=True):
        check_site_count(scenario, k)
    return [
        Run(scenario, seed, model, k)
        for model in MODELS
        for scenario, k in zip(scenarios, counts, strict=True)
        for seed in seeds
    ]


def _spread(values: Sequence[float], digits: int) -> str:
    """'median [q1-q3]' over the seeds."""
    s = describe(values)
    return f"{s.median:.{digits}f} [{s.q1:.{digits}f}-{s.q3:.{digits}f}]"


def table_rows(rows: Sequence[dict]) -> list[dict]:
    """One Table-2 row per model and workspace: medians with interquartile ranges."""
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        groups.setdefault((row["model"], row["scenario"], row["sites"]), []).append(row)
    table = []
    for (model, scenario, sites), runs in groups.items():
        total = runs[0]["particles_total"]
        table.append(
            {
                "model": model,
                "scenario": scenario,
                "sites": sites,
                "path length (m)": _spread([r["path_length_m"] for r in runs], 2),
                "particles collected": (
                    f"{_spread([r['particles_collected'] for r in runs], 0)} of {total}"
                ),
                "sites visited": _spread([r["sites_visited"] for r in runs], 0),
            }
        )
    return table


def write_outputs(out: Path, rows: Sequence[dict], table: Sequence[dict]) -> list[Path]:
    """compare.csv, compare.md and compare.png in `out`."""
    out.mkdir(parents=True, exist_ok=True)
    csv_path, md_path, png_path = out / "compare.csv", out / "compare.md", out / "compare.png"
    write_csv(csv_path, rows, CSV_COLUMNS)
    md_path.write_text(
        "Online model against the offline TSP baseline: median [interquartile range] "
        f"over {len({r['seed'] for r in rows})} seeds.\n\n" + markdown_table(table, TABLE_COLUMNS)
    )
    draw_comparison(rows, png_path)
    return [csv_path, md_path, png_path]


def draw_comparison(rows: Sequence[dict], path: Path) -> None:
    """Box plots per workspace: share of particles collected, path length, sites visited."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    workspaces = list(dict.fromkeys((r["scenario"], r["sites"]) for r in rows))
    metrics = (
        ("particles collected (share)", lambda r: r["particles_collected"] / r["particles_total"]),
        ("path length (m)", lambda r: r["path_length_m"]),
        ("sites visited", lambda r: r["sites_visited"]),
    )
    fig, axes = plt.subplots(1, len(metrics), figsize=(5 * len(metrics), 4.2))
    positions = np.arange(len(workspaces))
    for ax, (label, value) in zip(axes, metrics, strict=True):
        for offset, model, colour in ((-0.18, "online", "tab:blue"), (0.18, "tsp", "tab:orange")):
            data = [
                [value(r) for r in rows if (r["scenario"], r["sites"]) == w and r["model"] == model]
                for w in workspaces
            ]
            box = ax.boxplot(data, positions=positions + offset, widths=0.3, patch_artist=True)
            for patch in box["boxes"]:
                patch.set_facecolor(colour)
            box["boxes"][0].set_label(model)
        ax.set_xticks(positions, [f"{name}\n{k} sites" for name, k in workspaces], fontsize=8)
        ax.set_title(label)
    axes[0].legend()
    fig.suptitle("online model against the offline TSP baseline")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

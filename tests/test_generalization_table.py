"""benchmarks/generalization_table.py: the README's split table from the benchmark's CSVs."""

from __future__ import annotations

import csv
import importlib.util
import json
import sys
from pathlib import Path

BENCHMARKS = Path(__file__).parents[1] / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))  # generalization_table.py imports generalization.py
SCRIPT = BENCHMARKS / "generalization_table.py"
spec = importlib.util.spec_from_file_location("generalization_table", SCRIPT)
generalization_table = importlib.util.module_from_spec(spec)
spec.loader.exec_module(generalization_table)

COLUMNS = ["family", "workspace", "episode_seed", "delivered_share", "particles_total"]
COLUMNS += ["particles_delivered", "lost_after_collection", "reached_goal", "hard_cap", "crashed"]


def write(path: Path, runs: list[tuple[str, int, float]]) -> Path:
    """Runs of 10 particles each, as (family, workspace, delivered share)."""
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(COLUMNS)
        for family, workspace, share in runs:
            delivered = round(10 * share)
            writer.writerow([family, workspace, 0, share, 10, delivered, 10 - delivered])
    return path


def test_runs_split_at_a_workspace_seed_and_a_later_csv_replaces_an_earlier_run(tmp_path, capsys):
    old = write(tmp_path / "old.csv", [("open", 0, 0.0), ("open", 9, 0.4), ("open_3d", 1, 0.2)])
    new = write(tmp_path / "new.csv", [("open", 0, 1.0), ("open", 1, 0.8), ("walls", 8, 0.1)])
    assert generalization_table.main([str(old), str(new), "--split", "8"]) == 0
    result = json.loads(capsys.readouterr().out.splitlines()[-1])
    rows = {row["family"]: row for row in result["families"]}
    assert [row["family"] for row in result["families"]] == ["open", "walls", "open_3d", "overall"]
    assert rows["open"]["median_below"] == 0.9 and rows["open"]["q1_below"] == 0.85
    assert rows["open"]["median_from"] == 0.4 and rows["walls"]["median_below"] is None
    assert result["runs"] == 5 and result["fates"]["delivered"] == round(25 / 50, 3)


def test_a_file_that_is_not_a_generalization_csv_is_one_line_and_exit_2(tmp_path, capsys):
    other = tmp_path / "other.csv"
    other.write_text("family,workspace\nopen,0\n")
    assert generalization_table.main([str(other)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a generalization.csv" in err[0]

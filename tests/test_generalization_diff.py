"""benchmarks/generalization_diff.py pairs two generalization runs workspace by workspace."""

from __future__ import annotations

import csv
import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).parents[1] / "benchmarks" / "generalization_diff.py"
spec = importlib.util.spec_from_file_location("generalization_diff", SCRIPT)
generalization_diff = importlib.util.module_from_spec(spec)
spec.loader.exec_module(generalization_diff)


def write(path: Path, shares: dict[tuple[str, int], float]) -> Path:
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["family", "workspace", "episode_seed", "delivered_share"])
        for (family, workspace), share in shares.items():
            writer.writerow([family, workspace, 0, share])
    return path


def test_pairs_are_matched_by_workspace_and_counted(tmp_path, capsys):
    base = write(tmp_path / "a.csv", {("open", 0): 0.2, ("open", 1): 0.5, ("walls", 0): 0.0})
    new = write(tmp_path / "b.csv", {("walls", 0): 0.3, ("open", 1): 0.4, ("open", 0): 0.2})
    assert generalization_diff.main([str(base), str(new)]) == 0
    rows = generalization_diff.compare(
        generalization_diff.read_shares(base), generalization_diff.read_shares(new)
    )
    by_family = {row["family"]: row for row in rows}
    counts = tuple(by_family["open"][k] for k in ("wins", "losses", "ties"))
    assert counts == (0, 1, 1)
    assert by_family["walls"]["mean"] == 0.3
    assert by_family["overall"]["pairs"] == 3
    assert '"overall"' in capsys.readouterr().out.splitlines()[-1]


def test_a_file_that_is_not_a_generalization_csv_is_one_line_and_exit_2(tmp_path, capsys):
    other = tmp_path / "other.csv"
    other.write_text("a,b\n1,2\n")
    assert generalization_diff.main([str(other), str(other)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a generalization.csv" in err[0]

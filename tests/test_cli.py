"""The `fluidbench` command's behaviour beyond bad input (tests/test_cli_errors.py): version, list, both spellings
of the preset flag, report groupings and metrics, the printed run summary, the plot options."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fluidbench import __version__
from fluidbench.bench.store import read_rows
from fluidbench.cli import main
from tests import ROOT

PAPER = ROOT / "problems" / "paper_walls.toml"


def _quick_run(out: Path, *extra: str) -> list[str]:
    return ["run", "--problems", str(PAPER), "--runs", "1", "--budget", "0.5", "--executor", "inline",
            "--out", str(out), *extra]


@pytest.fixture(scope="module")
def result_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("cli") / "res"
    assert main(_quick_run(out, "--planner", "rrtconnect,fluid_paper")) == 0
    return out


def test_version(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0 and capsys.readouterr().out == f"fluidbench {__version__}\n"


def test_list_groups_problems_by_family(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(["list"]) == 0
    out = capsys.readouterr().out.splitlines()
    problems = out[out.index(next(line for line in out if line.startswith("problems"))) + 1:]
    families = {line.split()[0]: int(line.split()[1]) for line in problems}
    assert families["paper"] == 3 and families["walls"] == 50 and len(problems) == len(families) < 10
    assert main(["list", "--problems"]) == 0
    assert sum("family=walls " in line for line in capsys.readouterr().out.splitlines()) == 50  # not walls-dof4


def test_run_takes_planner_and_keeps_summary_per_problem(result_dir):
    runs = pd.read_parquet(result_dir / "runs.parquet")
    assert sorted(runs["preset"].unique()) == ["fluid_paper", "rrtconnect"]
    assert set(runs["query"]) == {"paper", "alt_goal"}
    # the per-query view is printed (next test); summary.md keeps one row per problem and preset
    summary = (result_dir / "summary.md").read_text(encoding="utf-8")
    assert "| query" not in summary


def test_run_prints_a_compact_summary_per_problem(tmp_path, capsys):
    assert main(_quick_run(tmp_path / "r", "--planners", "rrtconnect,fluid_paper")) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[0] == "paper_walls (paper)"
    assert lines[1].split() == ["preset", "valid", "time", "ms", "to", "valid", "ms", "length", "rad", "smooth"]
    assert {line.split()[0] for line in lines[2:4]} == {"fluid_paper", "rrtconnect"}
    assert max(len(line) for line in lines[:-1]) <= 100  # the last line names the folder
    assert "summary.md" in lines[-1]


def test_plan_takes_planners_too(capsys):
    assert main(["plan", str(PAPER), "--planners", "rrtconnect", "--query", "paper"]) == 0
    assert "paper_walls / paper / rrtconnect" in capsys.readouterr().out


def test_plan_is_one_run_of_a_suite(tmp_path, capsys):
    """plan --json prints the row fluidbench run stores for the same query, preset and seed: OMPL seeded, so the same
    path, and graded (valid, simplified) the same way."""
    assert main(["plan", str(PAPER), "--planner", "rrtconnect", "--query", "paper", "--seed", "3", "--json"]) == 0
    row = json.loads(capsys.readouterr().out)
    assert main(_quick_run(tmp_path / "r", "--planners", "rrtconnect", "--seed", "3")) == 0
    rows, _ = read_rows(tmp_path / "r" / "runs.jsonl")
    stored = next(r for r in rows if r["query"] == "paper")
    assert row["seed"] == stored["seed"] == 3 and row["valid"] is stored["valid"] is True
    np.testing.assert_array_equal(np.array(row["path"]), np.array(stored["path"]))
    assert row["path_length_simplified"] == pytest.approx(stored["path_length_simplified"], rel=1e-12)


def test_plan_refuses_two_presets(capsys):
    assert main(["plan", str(PAPER), "--planner", "rrtconnect,prm"]) == 2
    err = capsys.readouterr().err
    assert err == "fluidbench: command line: --planner: plan runs one preset, got 2: 'rrtconnect,prm'\n"


@pytest.mark.parametrize("by, keys", [("family", ["family", "preset"]),
                                      ("problem", ["family", "problem", "preset"]),
                                      ("query", ["family", "problem", "query", "preset"])])
def test_report_by(result_dir, capsys, by, keys):
    assert main(["report", str(result_dir), "--by", by, "--format", "csv"]) == 0
    header = capsys.readouterr().out.splitlines()[0].split(",")
    assert header[:len(keys) + 1] == [*keys, "runs"]


def test_report_metrics_narrow_the_table(result_dir, capsys):
    assert main(["report", str(result_dir), "--metrics", "time_s,path_length"]) == 0
    header = capsys.readouterr().out.splitlines()[0]
    assert "time (ms)" in header and "path length (rad)" in header and "checks" not in header
    assert main(["report", str(result_dir), "--metrics", "speed"]) == 2
    assert "--metrics: unknown metric 'speed' (known: time_s," in capsys.readouterr().err


def test_report_tiers_of_the_committed_family_sweep(capsys):
    families = ROOT / "results" / "families"
    assert main(["report", str(families), "--format", "tiers"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("| preset | easy (n = ") and "| hard (n = " in lines[0]
    assert any(line.startswith("| `straight` | 0 % · - |") for line in lines)
    assert main(["report", str(families), "--format", "tiers", "--by", "family"]) == 0
    assert capsys.readouterr().out.splitlines()[0] == "| family | preset | easy | medium | hard |"
    assert main(["report", str(families), "--format", "tiers", "--by", "query"]) == 2
    assert "--by: --format tiers takes --by family, not --by query" in capsys.readouterr().err


def test_report_links_of_the_committed_dof_study(capsys):
    dof = ROOT / "results" / "dof"
    assert main(["report", str(dof), "--format", "links"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("| preset | 2 links (n = ") and "| 7 links (n = " in lines[0]
    assert {line.split("|")[1].strip() for line in lines[2:]} >= {"`fluid`", "`rrtconnect_exact`"}
    assert main(["report", str(dof), "--format", "links", "--by", "family"]) == 2
    assert "--by: --format links takes no --by, not --by family" in capsys.readouterr().err


def test_report_tiers_needs_tiers(result_dir, capsys):
    assert main(["report", str(result_dir), "--format", "tiers"]) == 2
    assert "tier: no run has a difficulty tier" in capsys.readouterr().err


def _printed(capsys) -> set[str]:
    return {Path(line).name for line in capsys.readouterr().out.split()}


def test_plot_options_choose_the_files(result_dir, capsys):
    capsys.readouterr()
    assert main(["plot", str(result_dir), "--kinds", "rates,metrics", "--formats", "png"]) == 0
    assert _printed(capsys) == {"rates.png", "metrics-paper.png"}  # the default: a summary per family
    assert main(["plot", str(result_dir), "--by", "problem", "--kinds", "metrics", "--formats", "svg"]) == 0
    assert _printed(capsys) == {"metrics-paper_walls.svg"}
    assert main(["plot", str(result_dir), "--kinds", "arm-frames", "--queries", "paper_walls/paper",
                 "--formats", "png"]) == 0
    assert _printed(capsys) == {"paths-paper_walls-paper.png"}
    assert main(["plot", str(result_dir), "--by", "query", "--kinds", "arm-frames", "--formats", "png"]) == 0
    assert _printed(capsys) == {"paths-paper_walls-paper.png", "paths-paper_walls-alt_goal.png"}


@pytest.mark.parametrize("flags, message", [
    (["--kinds", "bars"], "command line: --kinds: unknown kind 'bars' (known: rates, metrics, cost-vs-time, "
                          "arm-frames, cspace, all)"),
    (["--by", "tier"], "command line: --by: expected one of family, problem, query, got 'tier'"),
    (["--formats", "png,docx"], "command line: --formats: unknown format 'docx'"),
    (["--queries", "nope"], "--queries: no query 'nope' in the runs"),
])
def test_plot_options_are_checked(result_dir, capsys, flags, message):
    assert main(["plot", str(result_dir), *flags]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("command", [["report"], ["plot"], ["claims"], ["export", "--arena-db", "x.db"]])
def test_an_interrupted_folder_points_to_resume(tmp_path, capsys, command):
    out = tmp_path / "cut"
    assert main(_quick_run(out, "--planners", "rrtconnect")) == 0
    (out / "runs.parquet").unlink()  # what a kill before the end leaves: runs.jsonl and meta.json
    meta = json.loads((out / "meta.json").read_text())
    capsys.readouterr()
    assert main([command[0], str(out), *command[1:]]) == 2
    err = capsys.readouterr().err
    assert err == (f"fluidbench: {out}: DIR: interrupted: 2 runs stored, no final table; run "
                   f"`{meta['command']} --resume` to complete it\n")


@pytest.mark.parametrize("family", ["mixed", "walls"])
def test_problems_generate_writes_labelled_scenes_of_every_family(tmp_path, capsys, family):
    assert main(["problems", "generate", family, "--count", "2", "--seed", "3", "--queries", "2",
                 "--label-iterations", "3000", "--label-seeds", "2", "--out", str(tmp_path)]) == 0
    from fluidbench.world.problem import load_problems

    problems = load_problems([tmp_path])
    assert len(problems) == 2 and all(p.family == family for p in problems)
    solvable = [q for p in problems for q in p.queries if q.solvable]
    assert len(solvable) == 4 and all(q.tier in ("easy", "medium", "hard") and q.witness is not None for q in solvable)
    out = capsys.readouterr().out
    assert f"2 {family} scenes written" in out and " unsolvable)" in out


def test_problems_label_labels_once_and_then_changes_nothing(tmp_path, capsys):
    path = tmp_path / "mine.toml"
    path.write_text((ROOT / "docs" / "examples" / "wall_and_box.toml").read_text(encoding="utf-8"), encoding="utf-8")
    flags = ["--label-iterations", "5000", "--label-seeds", "2", "--seed", "3"]
    assert main(["problems", "label", str(tmp_path), *flags]) == 0
    assert capsys.readouterr().out == f"{path}: 7 queries labelled\n"
    labelled = path.read_bytes()
    assert main(["problems", "label", str(path), *flags]) == 0
    assert capsys.readouterr().out == f"{path}: nothing to label\n" and path.read_bytes() == labelled
    from fluidbench.world.problem import load_problem

    assert all(q.tier is not None for q in load_problem(path).queries)


@pytest.mark.parametrize("args, message", [
    ([str(ROOT / "tests" / "bad_problems" / "witness_collides.toml")],
     "witness_collides.toml: queries[0].witness: collides with an obstacle on segment 0"),
    (["nope.toml"], "nope.toml: file: no such file"),
    ([str(PAPER), "--label-seeds", "0"], "command line: --label-seeds: must be an integer >= 1, got 0"),
])
def test_problems_label_bad_input_is_one_line_and_writes_nothing(args, message, capsys, tmp_path):
    before = PAPER.read_bytes()
    assert main(["problems", "label", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("fluidbench: ") and err.count("\n") == 1 and message in err, err
    assert PAPER.read_bytes() == before

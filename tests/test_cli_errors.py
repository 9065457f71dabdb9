"""Bad input through `fluidbench run`: one line on stderr naming the file, the field and the reason, exit status 2, no
traceback, nothing run and no output folder (docs/problems.md, docs/cli.md). Problems: the tests/bad_problems corpus (expected messages
from tests/world/test_problem.py); presets: the tests/bad_presets corpus; plus bad command-line values."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from fluidbench.cli import main
from tests import ROOT
from tests.world.test_problem import BAD as BAD_PROBLEMS
from tests.world.test_problem import BAD_CASES as BAD_PROBLEM_CASES

BAD_PRESETS = ROOT / "tests" / "bad_presets"
PAPER = ROOT / "problems" / "paper_walls.toml"

BAD_PRESET_CASES = {
    "unknown_og_planner": "planner: unknown OMPL planner 'og.RRTConect'; available: og.AORRTC,",
    "unknown_param": "params: unknown param 'rnage' for og.RRTConnect; settable: cost_threshold,",
    "mistyped_param": "params: param 'range' of og.RRTConnect: bad value 'far' for setRange()",
    "unknown_fluid_param": "params: unknown param 'modle' (known: ",
    "mistyped_fluid_param": "params: guard_band_rad: must be a finite number >= 0, not 'wide'",
    "negative_cost_threshold": "params: param 'cost_threshold' of og.RRTstar: expected a positive number",
    "params_not_table": "params: must be a table",
    "impl_without_colon": "impl: must look like module:Class, not 'fluidbench.planning.fluid.FluidPlanner'",
    "impl_not_importable": "impl: cannot import 'no_such_module_xyz:Planner': No module named 'no_such_module_xyz'",
    "impl_missing_class": "impl: cannot import 'fluidbench.planning.fluid:NoSuchPlanner': module 'fluidbench.planning.fluid' has no "
                          "attribute 'NoSuchPlanner'",
    "impl_import_raises": "impl: cannot import 'tests.broken_module:Planner': this module is broken on purpose",
    "impl_without_from_params": "impl: 'fluidbench.world.scene:Scene' has no from_params(name, params)",
    "unknown_top_field": "colour: unknown field (allowed: description, planner, impl, anytime, checker, "
                         "resolution_rad, role, params)",
    "unknown_role": "role: must be one of subject, baseline, reference, not 'judge'",
    "unknown_checker": "checker: must be one of fcl, exact, not 'fast'",
    "impl_with_resolution": "resolution_rad: unknown param 'resolution_rad'",
    "negative_resolution": "resolution_rad: must be a positive number of rad or \"ompl\", not -0.01",
    "resolution_not_a_number": "resolution_rad: must be a positive number of rad or \"ompl\", not 'coarse'",
    "syntax_error": "toml: Invalid value (at line 2, column 11)",
    "encoding": "file: not UTF-8 text",
    "planner_and_impl": "planner: give exactly one of `planner` (an og.* name) or `impl` (module:Class)",
    "no_planner": "planner: give exactly one of `planner`",
    "planner_not_string": "planner: must be a non-empty string",
    "anytime_not_bool": "anytime: must be true or false",
}


def _run_fails(args: list[str], capsys, out: Path) -> str:
    code = main(["run", *args, "--out", str(out), "--runs", "1", "--budget", "0.1"])
    captured = capsys.readouterr()
    assert code == 2, captured
    err = captured.err
    assert err.startswith("fluidbench: ") and err.endswith("\n") and err.count("\n") == 1, err
    assert "Traceback" not in err and captured.out == ""
    assert not out.exists()
    return err[len("fluidbench: "):-1]


def test_preset_corpus_is_complete_and_distinct():
    files = sorted(BAD_PRESETS.glob("*.toml"))
    assert {f.stem for f in files} == set(BAD_PRESET_CASES)
    assert len({f.read_bytes() for f in files}) == len(files) >= 6


@pytest.mark.parametrize("stem", sorted(BAD_PROBLEM_CASES))
def test_bad_problem_file(stem, capsys, tmp_path):
    path = BAD_PROBLEMS / f"{stem}.toml"
    message = _run_fails(["--problems", str(path), "--planners", "rrtconnect"], capsys, tmp_path / "out")
    assert message.startswith(f"{path}: ") and BAD_PROBLEM_CASES[stem] in message, message


@pytest.mark.parametrize("stem", sorted(BAD_PRESET_CASES))
def test_bad_preset_file(stem, capsys, tmp_path):
    path = BAD_PRESETS / f"{stem}.toml"
    message = _run_fails(["--problems", str(PAPER), "--planners", f"rrtconnect,{path}"], capsys, tmp_path / "out")
    assert message.startswith(f"{path}: ") and BAD_PRESET_CASES[stem] in message, message


@pytest.mark.parametrize("args, expected", [
    (["--planners", "rrtconnect,nope"], "--planners: unknown preset 'nope' (known: "),
    (["--planners", "rrtconect"], "--planners: unknown preset 'rrtconect'; did you mean 'rrtconnect'? (known: "),
    (["--planners", ""], "command line: --planners: expected comma-separated names, got ''"),
    (["--planners", "rrtconnect,,prm"], "command line: --planners: expected comma-separated names"),
    (["--planners", "rrtconnect@-1"], "--planners: 'rrtconnect@-1': must be a positive number of rad or \"ompl\""),
    (["--planners", "fluid@0"], "--planners: 'fluid@0': must be a positive number of rad or \"ompl\""),
    (["--problems", "no/such/file.toml"], "no/such/file.toml: file: no such file"),
    (["--runs", "0"], "command line: --runs: must be an integer >= 1, got 0"),
    (["--budget", "-1"], "command line: --budget: must be a finite number of seconds > 0, got -1.0"),
    (["--budget", "nan"], "command line: --budget: must be a finite number of seconds > 0, got nan"),
    (["--seed", "0"], "command line: --seed: must be an integer >= 1 (OMPL replaces seed 0 by 1), got 0"),
    (["--jobs", "0"], "command line: --jobs: must be an integer >= 1, got 0"),
    (["--grace", "-2"], "command line: --grace: must be a finite number of seconds >= 0, got -2.0"),
    (["--executor", "inline", "--jobs", "2"], "command line: --jobs: the inline executor runs one run at a time"),
    (["--executor", "inline", "--scheduler", "tcp://127.0.0.1:1"], "command line: --scheduler: needs --executor dask"),
])
def test_bad_command_line_values(args, expected, capsys, tmp_path):
    out = tmp_path / "out"
    code = main(["run", "--problems", str(PAPER), "--planners", "rrtconnect", "--out", str(out), *args])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and expected in err and "Traceback" not in err, err
    assert not out.exists()


def test_empty_problem_folder(capsys, tmp_path):
    (tmp_path / "empty").mkdir()
    message = _run_fails(["--problems", str(tmp_path / "empty")], capsys, tmp_path / "out")
    assert message == f"{tmp_path / 'empty'}: file: directory holds no *.toml problem files"


def test_as_a_real_process(tmp_path):
    """The console entry point itself: exit status 2, one stderr line, no traceback, no folder."""
    out = tmp_path / "out"
    bad = BAD_PROBLEMS / "nan_link.toml"
    done = subprocess.run([sys.executable, "-m", "fluidbench.cli", "run", "--problems", str(bad), "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr == f"fluidbench: {bad}: arm.links[1]: not a finite number (nan)\n"
    assert done.stdout == "" and not out.exists()


def _one_line(capsys) -> str:
    captured = capsys.readouterr()
    err = captured.err
    assert err.startswith("fluidbench: ") and err.count("\n") == 1 and "Traceback" not in err, err
    return err[len("fluidbench: "):-1]


def test_claims_with_a_missing_scaling_folder(capsys, tmp_path):
    result = tmp_path / "res"
    assert main(["run", "--problems", str(PAPER), "--planners", "rrtconnect", "--runs", "1", "--budget", "0.3",
                 "--executor", "inline", "--out", str(result)]) == 0
    capsys.readouterr()
    assert main(["claims", str(result), "--scaling", str(tmp_path / "nowhere")]) == 2
    assert _one_line(capsys) == (f"{tmp_path / 'nowhere'}: --scaling: not a result folder (no runs.parquet; run "
                                 "`fluidbench scaling --out DIR` first)")
    assert not (result / "claims.md").exists()


def test_an_unwritable_plot_file_is_one_line(capsys):
    assert main(["plan", str(PAPER), "--planner", "rrtconnect", "--plot", "/proc/fluidbench/plan.png"]) == 2
    assert _one_line(capsys).startswith("/proc/fluidbench")


@pytest.mark.parametrize("command", [["paper", "--out", "/proc/fluidbench-paper"],
                                     ["scaling", "--out", "/proc/fluidbench-scaling"]])
def test_studies_refuse_an_unwritable_out(capsys, command):
    assert main([*command, "--runs", "1"]) == 2
    assert _one_line(capsys).startswith(f"{command[-1]}: --out: cannot write in /proc: ")


def test_paper_writes_results_paper_unless_told():
    from fluidbench.cli import build_parser

    assert build_parser().parse_args(["paper"]).out == "results/paper"
    assert build_parser().parse_args(["paper", "--out", "results/reference"]).out == "results/reference"


@pytest.mark.parametrize("command", [
    ["plan", str(PAPER), "--planner", "rrtconnect"], ["bench"], ["resolution"], ["paper", "--out", "unused"],
    ["run", "--problems", str(PAPER)],
])
def test_every_command_words_a_bad_budget_the_same(command, capsys):
    assert main([*command, "--budget", "-1"]) == 2
    assert capsys.readouterr().err == "fluidbench: command line: --budget: must be a finite number of seconds > 0, got -1.0\n"


@pytest.mark.parametrize("args, expected", [
    (["plan", str(PAPER), "--planner", "rrtconnect", "--query", "nope"],
     "command line: --query: problem 'paper_walls' has no query 'nope' (queries: paper, alt_goal)"),
    (["report", str(ROOT / "results" / "dynamic"), "--by", "tier"],
     "command line: --by: a folder of episodes is grouped by one of "),
])
def test_bad_values_found_by_the_library_are_one_line_errors(args, expected, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"fluidbench: {expected}") and err.count("\n") == 1 and "Traceback" not in err, err


@pytest.mark.parametrize("args, expected", [
    (["scaling", "--counts", "1,x"], "--counts: expected comma-separated integers, got '1,x'"),
    (["scaling", "--counts", "0,2"], "--counts: every count must be >= 1, got '0,2'"),
    (["resolution", "--resolutions", "0.01,abc"], "--resolutions: expected comma-separated numbers or ompl, got "
                                                  "'0.01,abc'"),
    (["dof", "--dofs", "2,x"], "--dofs: expected comma-separated integers, got '2,x'"),
    (["dynamic", "--speed-scale", "1,fast"], "--speed-scale: expected comma-separated numbers, got '1,fast'"),
])
def test_bad_number_lists_are_one_line_errors(args, expected, capsys, tmp_path):
    """Every comma-separated list of numbers is parsed by one rule: a word that is not a number is bad input naming
    the flag (not a ValueError's traceback), before anything is written."""
    out = tmp_path / "out"
    assert main([*args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == f"fluidbench: command line: {expected}\n" and not out.exists(), err


def test_only_the_projects_input_errors_are_bad_input(monkeypatch):
    """A KeyError or ValueError that is not an InputError is a bug: main lets it through (a traceback, exit 1 from the
    console script) instead of reporting it as bad input."""
    import fluidbench.cli.problems as commands  # the module whose parser dispatches `list`

    for error in (KeyError("not an input error"), ValueError("not an input error")):
        def broken(args, error=error):
            raise error

        monkeypatch.setattr(commands, "cmd_list", broken)
        with pytest.raises(type(error), match="not an input error"):
            main(["list"])

"""fluidbench.bench.conformance and `fluidbench check-planner`: an honest planner written outside the package (the
detour example) passes; planners that break the contract (invalid paths reported as EXACT_SOLUTION, a wrong return
type, an exception) fail with one line per failed check; exit 0 pass, 1 fail, 2 bad input."""

from __future__ import annotations

import numpy as np
import pytest

from fluidbench import check_planner
from fluidbench.cli import main
from fluidbench.planning.contract import Status
from tests import ROOT

EXAMPLES = ROOT / "docs" / "examples"


def test_the_detour_example_passes():
    result = check_planner(EXAMPLES / "detour.toml")
    assert result.passed, result.lines()
    assert result.lines() == [f"detour: all {len(result.results)} checks pass"]
    by = {r.name: r.status for r in result.results}
    assert by["straight_query"] == Status.EXACT_SOLUTION and by["hard_query"] == Status.TIMEOUT  # honest failure


@pytest.mark.parametrize("fault, failed, reason", [
    ("Straight", {"hard_query", "invalid_start", "invalid_goal", "independent_solves"},
     "EXACT_SOLUTION with an invalid path: collision on segment 0 at the strict resolution"),
    ("WrongStart", {"hard_query", "straight_query", "invalid_start", "invalid_goal", "independent_solves"},
     "EXACT_SOLUTION with an invalid path: path does not start at the start"),
    ("StopsShort", {"hard_query", "straight_query", "invalid_start", "invalid_goal", "independent_solves"},
     "EXACT_SOLUTION with an invalid path: path does not end at the goal"),
    ("NanWaypoint", {"hard_query", "straight_query", "invalid_start", "invalid_goal", "independent_solves"},
     "EXACT_SOLUTION with an invalid path: path has a non-finite waypoint"),
    ("LeavesBounds", {"hard_query", "straight_query", "invalid_start", "invalid_goal", "independent_solves"},
     "EXACT_SOLUTION with an invalid path: path leaves the joint bounds"),
    ("ExactWithoutPath", {"hard_query", "straight_query", "invalid_start", "invalid_goal", "independent_solves"},
     "EXACT_SOLUTION with an invalid path: no path"),
    ("WrongReturn", {"hard_query", "straight_query", "invalid_start", "invalid_goal", "independent_solves"},
     "solve returned str, not a PlanResult"),
    ("RaisesInSolve", {"hard_query", "straight_query", "invalid_start", "invalid_goal", "independent_solves"},
     "solve raised RuntimeError: deliberate failure in solve"),
    ("RaisesInSetup", {"setup"}, "ValueError: deliberate failure in setup"),
])
def test_a_planner_that_breaks_the_contract_fails_the_checks_it_breaks(tmp_path, fault, failed, reason):
    preset = tmp_path / f"{fault.lower()}.toml"
    preset.write_text(f'impl = "tests.faulty_planners:{fault}"\n', encoding="utf-8")
    result = check_planner(preset)
    assert not result.passed
    assert {r.name for r in result.failures} == failed
    assert all(line.startswith(f"{preset.stem}: ") and "\n" not in line for line in result.lines())
    first = result.failures[0]
    assert first.reason == reason or first.reason.startswith(reason), first.reason


def test_the_command_exits_0_on_pass_1_on_fail_2_on_bad_input(tmp_path, capsys):
    assert main(["check-planner", str(EXAMPLES / "detour.toml")]) == 0
    assert capsys.readouterr().out == "detour: all 6 checks pass\n"
    faulty = tmp_path / "through_walls.toml"
    faulty.write_text('impl = "tests.faulty_planners:Straight"\n', encoding="utf-8")
    assert main(["check-planner", str(faulty)]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 4 and lines[0] == ("through_walls: hard_query: EXACT_SOLUTION with an invalid path: collision "
                                            "on segment 0 at the strict resolution")
    assert main(["check-planner", str(ROOT / "tests" / "bad_presets" / "unknown_role.toml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "role: must be one of subject, baseline, reference" in err
    assert main(["check-planner", "rrtconect"]) == 2
    assert ": PRESET_OR_TOML: unknown preset 'rrtconect'; did you mean 'rrtconnect'?" in capsys.readouterr().err
    assert main(["check-planner", "rrtconnect", "--budget", "0"]) == 2
    assert "--budget: must be a finite number of seconds > 0" in capsys.readouterr().err


def test_a_planner_class_is_checked_as_given(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES))
    from detour_planner import DetourPlanner

    result = check_planner(DetourPlanner)
    assert result.passed and result.preset == "detour"


@pytest.mark.parametrize("links", [2, 3, 4, 5, 6, 7])
@pytest.mark.parametrize("preset", ["fluid", "rrtconnect_exact"])
def test_every_check_passes_on_the_n_link_scenes(preset, links):
    """The same checks on the n-link scene (walls, a disk, a box, a non-convex polygon): the fluid planner (the
    3-link one at n = 3, the n-link one beyond) and RRTConnect keep the contract and solve its queries."""
    result = check_planner(preset, links=links)
    assert result.passed, result.lines()
    by = {r.name: r.status for r in result.results}
    assert by["hard_query"] == by["straight_query"] == Status.EXACT_SOLUTION
    assert (by["invalid_start"], by["invalid_goal"]) == (Status.INVALID_START, Status.INVALID_GOAL)


def test_the_n_link_scenes_are_what_they_say():
    """Each scene's arm has n links of 3 m in all; its hard query's straight segment collides and its straight one is
    free at a tenth of the resolution (FCL); the stretched arm (the invalid ends) collides; a bad n is refused."""
    from fluidbench.bench.conformance import link_scene

    for links in range(2, 8):
        problem = link_scene(links)
        assert problem.dof == links and sum(problem.arm.links) == pytest.approx(3.0)
        assert {o.TYPE for o in problem.obstacles} == {"wall", "disk", "box", "polygon"}
        hard, straight = problem.query("hard"), problem.query("straight")
        assert not problem.scene.motion_valid(hard.start, hard.goal, problem.resolution_rad)
        assert problem.scene.motion_valid(straight.start, straight.goal, problem.resolution_rad / 10)
        assert not problem.scene.is_valid(np.zeros(links))
    with pytest.raises(ValueError, match="links: must be one of 2..7"):
        link_scene(8)


def test_the_command_runs_the_n_link_scene(capsys):
    assert main(["check-planner", str(EXAMPLES / "detour.toml"), "--links", "5"]) == 0
    assert capsys.readouterr().out == "detour: all 6 checks pass\n"
    with pytest.raises(SystemExit):
        main(["check-planner", "fluid", "--links", "9"])
    assert "--links: invalid choice: 9" in capsys.readouterr().err

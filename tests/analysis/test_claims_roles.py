"""Roles in the claims (docs/planners.md, "Roles"): the subjects judged are the presets with role = "subject" (any
Python planner by default), not the fluid module path; every subject is judged against the strongest baseline, which
may be a Python planner with role = "baseline"; a reference preset is neither."""

from __future__ import annotations

import shutil

import pandas as pd
import pytest

import fluidbench
from fluidbench.analysis import claims as C
from fluidbench.planning.registry import PresetError, load_preset, preset_role
from tests import ROOT
from tests.analysis.test_claims import PLANNERS, _runs

EXAMPLES = ROOT / "docs" / "examples"
FREE = ROOT / "problems" / "free_space.toml"


def test_the_committed_presets_have_the_documented_roles():
    roles = {path.stem: load_preset(path).role for path in sorted((ROOT / "planners").glob("*.toml"))}
    assert roles.pop("straight") == "reference"
    assert {p for p, r in roles.items() if r == "subject"} == {"fluid", "fluid_paper"}
    assert all(r == "baseline" for p, r in roles.items() if p not in ("fluid", "fluid_paper"))


@pytest.mark.parametrize("value", ["judge", 1, ""])
def test_a_bad_role_is_a_one_line_error_naming_file_and_field(tmp_path, value):
    path = tmp_path / "mine.toml"
    path.write_text(f'planner = "og.RRTConnect"\nrole = {value!r}\n'.replace("'", '"'))
    with pytest.raises(PresetError) as error:
        load_preset(path)
    assert str(error.value).startswith(f"{path}: role: must be one of subject, baseline, reference, not ")
    with pytest.raises(PresetError, match="role: must be one of"):
        preset_role(path)


@pytest.fixture
def mixed(monkeypatch):
    """fluid (subject), mine (a second Python planner), detour (a Python planner, faster than rrtconnect), rrtconnect
    (an OMPL baseline), straight (reference, the fastest of all)."""
    for name, impl in (("mine", "mine_module:Mine"), ("detour", "detour_planner:DetourPlanner"),
                       ("straight", "fluidbench.planning.straight:StraightPlanner")):
        monkeypatch.setitem(PLANNERS, name, impl)
    return _runs({"fluid": {"time_s": (0.004, 0.05)}, "mine": {"time_s": (0.0005, 0.05)},
                  "detour": {"time_s": (0.001, 0.05)}, "rrtconnect": {"time_s": (0.002, 0.05)},
                  "straight": {"time_s": (0.0001, 0.05)}})


def test_every_subject_is_judged_against_the_strongest_baseline_a_python_one_included(mixed):
    runs = mixed
    roles = {"detour": "baseline"}
    assert C.classify_presets(runs, {**C.preset_roles(runs), **roles}) == {
        "detour": "first", "fluid": "subject", "mine": "subject", "rrtconnect": "first", "straight": "other"}
    table = C.claims_table(runs, roles=roles)
    assert set(table["preset"]) == {"fluid", "mine"}  # straight is a reference: no rows, and never a baseline
    efficient = table[table["key"] == "efficient_first"].set_index("preset")
    assert set(efficient["compared"]) == {"detour"}  # the fastest baseline, 2x faster than rrtconnect
    assert efficient.loc["fluid", "verdict"] == C.FAILS and efficient.loc["mine", "verdict"] == C.HOLDS
    assert "straight" not in efficient.loc["fluid", "evidence"]
    # without the role the Python planner is a subject of its own, and rrtconnect the only baseline
    default = C.claims_table(runs)
    assert set(default["preset"]) == {"fluid", "mine", "detour"}
    assert set(default.loc[default["key"] == "efficient_first", "compared"]) == {"rrtconnect"}


def test_the_fluid_rows_do_not_depend_on_other_subjects(mixed):
    """A second subject in the run leaves every fluid row as it was (each subject is judged on its own)."""
    runs = mixed
    alone = C.claims_table(runs[runs["preset"] != "mine"], roles={"detour": "baseline"})
    both = C.claims_table(runs, roles={"detour": "baseline"})
    pd.testing.assert_frame_equal(alone[alone["preset"] == "fluid"].reset_index(drop=True),
                                  both[both["preset"] == "fluid"].reset_index(drop=True))


def test_a_user_planner_with_role_subject_gets_claims_rows_from_real_runs(tmp_path):
    """docs/examples/detour.toml (role = "subject") and rrtconnect_exact, 10 real runs each on free space: the detour
    planner has a row per claim, its comparison claims judged against rrtconnect_exact, with verdicts."""
    presets = tmp_path / "presets"
    presets.mkdir()
    for name in ("detour.toml", "detour_planner.py"):
        shutil.copy(EXAMPLES / name, presets / name)
    out = tmp_path / "run"
    fluidbench.run_suite(str(FREE), [str(presets / "detour.toml"), "rrtconnect_exact"], runs=10, budget_s=0.2,
                         out=out)
    table = C.claims_table(out)
    mine = table[table["preset"] == "detour"].set_index("key")
    assert set(table["preset"]) == {"detour"} and list(mine.index) == list(C.CLAIMS)
    assert mine.loc["collision_free", "verdict"] == C.HOLDS  # 10/10 straight segments, all valid
    for key in ("smooth_first", "efficient_first", "efficient_first_setup10", "efficient_first_setup1"):
        assert mine.loc[key, "compared"] == "rrtconnect_exact", key
        assert mine.loc[key, "verdict"] in (C.HOLDS, C.CAVEATS, C.FAILS), (key, mine.loc[key, "evidence"])
    assert mine.loc["efficient_anytime", "verdict"] == C.NOT_MEASURED  # no anytime baseline in the run
    # the same preset file saying role = "baseline": no subject left to judge
    text = (presets / "detour.toml").read_text(encoding="utf-8").replace('role = "subject"', 'role = "baseline"')
    (presets / "detour.toml").write_text(text, encoding="utf-8")
    assert set(C.claims_table(out)["preset"]) == {"-"}

"""fluidbench.planning.registry: preset fields (checker, resolution_rad), resolution variants NAME@RES, the default suite."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fluidbench.planning.ompl.space import motion_resolution
from fluidbench.planning.registry import (
    DEFAULT_VARIANTS,
    available_presets,
    current_impl,
    load_preset,
    resolve_presets,
    split_variant,
)
from fluidbench.world.errors import InputError
from fluidbench.world.problem import load_problem
from tests import ROOT

PAPER = load_problem(ROOT / "problems" / "paper_walls.toml")
OMPL_DEFAULT = 0.01 * 2 * math.pi * math.sqrt(3)  # 1 % of the maximum extent of [-pi, pi]^3, rad


def test_exact_presets_and_aorrtc_are_committed():
    names = set(available_presets(ROOT / "planners"))
    for base in ("rrtconnect", "prm", "rrtstar", "bitstar", "aorrtc"):
        assert {base, f"{base}_exact"} <= names
        assert load_preset(ROOT / "planners" / f"{base}.toml").checker == "fcl"
        exact = load_preset(ROOT / "planners" / f"{base}_exact.toml")
        assert exact.checker == "exact" and exact.algorithm == load_preset(ROOT / "planners" / f"{base}.toml").algorithm
    assert load_preset(ROOT / "planners" / "aorrtc.toml").algorithm == "og.AORRTC"
    for name in ("fluid", "fluid_paper"):  # the label (the checker column) is the checker the planner uses
        preset = load_preset(ROOT / "planners" / f"{name}.toml")
        assert preset.checker == preset.build().options.checker == {"fluid": "exact", "fluid_paper": "fcl"}[name]


def test_the_checker_reaches_the_planner():
    planner = load_preset(ROOT / "planners" / "rrtconnect_exact.toml").build()
    planner.setup(PAPER)
    assert planner.checker == "exact" and planner.resolution_rad == pytest.approx(PAPER.resolution_rad)


@pytest.mark.parametrize("text, value", [("0.03", 0.03), ("ompl", OMPL_DEFAULT), ("OMPL", OMPL_DEFAULT)])
def test_resolution_variants(text, value):
    (preset,) = resolve_presets([f"rrtconnect_exact@{text}"], ROOT / "planners")
    assert preset.name == f"rrtconnect_exact@{text.lower()}" and preset.checker == "exact"
    assert preset.motion_resolution(PAPER) == pytest.approx(value, rel=1e-12)
    assert motion_resolution(PAPER, preset.resolution_rad) == pytest.approx(value, rel=1e-12)
    planner = preset.build()
    planner.setup(PAPER)
    assert planner.resolution_rad == pytest.approx(value, rel=1e-12)
    assert split_variant(preset.name) == ("rrtconnect_exact", text.lower())


def test_a_preset_file_can_set_the_resolution(tmp_path):
    path = tmp_path / "coarse.toml"
    path.write_text('planner = "og.RRTConnect"\nchecker = "exact"\nresolution_rad = "ompl"\n', encoding="utf-8")
    preset = load_preset(path)
    assert preset.resolution_rad == "ompl" and preset.motion_resolution(PAPER) == pytest.approx(OMPL_DEFAULT)


@pytest.mark.parametrize("text, value", [("0.03", 0.03), ("ompl", OMPL_DEFAULT)])
def test_fluid_resolution_variants_certify_at_their_resolution(text, value):
    """fluid@RES: the same rule as an OMPL variant (OMPL's motion_resolution), reaching the planner's certification
    and hops; the streamline is the same (the certification rejects nothing on the paper query), its checks fewer."""
    (preset,) = resolve_presets([f"fluid@{text}"], ROOT / "planners")
    assert preset.name == f"fluid@{text}" and preset.algorithm == "fluidbench.planning.fluid:FluidPlanner"
    assert preset.motion_resolution(PAPER) == pytest.approx(value, rel=1e-12)
    paths, checks = [], []
    for p in (load_preset(ROOT / "planners" / "fluid.toml"), preset):
        planner = p.build()
        planner.setup(PAPER)
        assert planner.resolution_rad == pytest.approx(p.motion_resolution(PAPER), rel=1e-12)
        PAPER.scene.reset_checks()
        result = planner.solve(PAPER.query("paper"), 5.0, 1)
        assert result.solved and result.info["rejected_steps"] == 0
        paths.append(result.path)
        checks.append(PAPER.scene.checks)
    np.testing.assert_array_equal(paths[0], paths[1])
    assert checks[1] < checks[0]


def test_a_fluid_preset_file_can_set_the_resolution(tmp_path):
    path = tmp_path / "coarse_fluid.toml"
    path.write_text('impl = "fluidbench.planning.fluid:FluidPlanner"\nresolution_rad = "ompl"\n', encoding="utf-8")
    preset = load_preset(path)
    assert preset.motion_resolution(PAPER) == pytest.approx(OMPL_DEFAULT)
    planner = preset.build()
    planner.setup(PAPER)
    assert planner.resolution_rad == pytest.approx(OMPL_DEFAULT)
    path.write_text('impl = "fluidbench.planning.fluid:FluidPlanner"\n[params]\nresolution_rad = 0.03\n',
                    encoding="utf-8")
    with pytest.raises(InputError, match="a preset field"):
        load_preset(path)


@pytest.mark.parametrize("name, reason", [("rrtconnect@0", "positive number"), ("rrtconnect@fine", "positive number"),
                                          ("fluid@0", "positive number"), ("nope@0.03", "unknown preset")])
def test_bad_variants_are_input_errors(name, reason):
    with pytest.raises(InputError, match=reason):
        resolve_presets([name], ROOT / "planners")


def test_an_impl_without_a_resolution_refuses_the_variant(tmp_path):
    (tmp_path / "plain.toml").write_text('impl = "tests.faulty_planners:Straight"\n', encoding="utf-8")
    with pytest.raises(InputError, match="resolution_rad"):
        resolve_presets(["plain@0.03"], tmp_path)


def test_the_default_suite_is_every_preset_plus_the_resolution_variants():
    presets = resolve_presets(None, ROOT / "planners")
    names = [p.name for p in presets]
    assert set(available_presets(ROOT / "planners")) <= set(names)
    for base, res in DEFAULT_VARIANTS:
        assert f"{base}@{res if isinstance(res, str) else format(res, 'g')}" in names
    assert len(names) == len(set(names))
    assert {p.checker for p in presets} == {"fcl", "exact"}  # the fluid presets label their own checks too


@pytest.mark.parametrize("old, new", [
    ("fluidbench.fluid:FluidPlanner", "fluidbench.planning.fluid:FluidPlanner"),
    ("fluidbench.fluid.planner:FluidPlanner", "fluidbench.planning.fluid.planner:FluidPlanner"),
    ("fluidbench.scene:Scene", "fluidbench.world.scene:Scene"),
    ("fluidbench.planning.fluid:FluidPlanner", "fluidbench.planning.fluid:FluidPlanner"),  # today's: unchanged
    ("fluidbench.bench.harness:X", "fluidbench.bench.harness:X"),  # a layer named like an old module: unchanged
    ("mypackage.planners:Mine", "mypackage.planners:Mine"),
])
def test_old_module_paths_are_read_as_todays(old, new):
    assert current_impl(old) == new


def test_a_preset_written_for_the_flat_layout_still_builds(tmp_path):
    path = tmp_path / "old_fluid.toml"
    path.write_text('impl = "fluidbench.fluid:FluidPlanner"\n[params]\nmodel = "paper"\n', encoding="utf-8")
    preset = load_preset(path)
    assert preset.algorithm == "fluidbench.planning.fluid:FluidPlanner"  # the planner column's value
    assert type(preset.build()).__name__ == "FluidPlanner"

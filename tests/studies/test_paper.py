"""fluidbench.studies.paper: the Fig. 7 cube-root demonstration and a reduced reproduction of the paper's cases."""

import json

import numpy as np
import pandas as pd
import pytest

from fluidbench.studies import paper as P


def test_cube_root_demo_goes_around_the_rounded_cube():
    demo = P.cube_root_demo()
    st = demo.stats
    assert st["reached_s_streamline"] and st["reached_eq11"]
    np.testing.assert_allclose(demo.q_path[0], P.CUBE_START)
    np.testing.assert_allclose(demo.q_path[-1], P.CUBE_GOAL)
    np.testing.assert_allclose(demo.q_path, np.cbrt(demo.s_path))  # eq. 7
    assert st["min_sphere_level"] > 1.0 and st["min_cube_level"] > 1.0 and st["min_cube_level_eq11"] > 1.0
    assert st["path_length_rad"] > st["straight_line_rad"]  # the straight line goes through the cube
    assert st["hausdorff_eq11_vs_mapped_rad"] < 0.05  # eq. 11 at unit speed reproduces the mapped streamline
    # the map is not a diffeomorphism: every plane q_i = 0 is crossed, dq/ds is huge there, crossings are normal
    assert sorted(c["axis"] for c in st["plane_crossings"]) == [1, 2, 3]
    assert st["max_dq_ds_norm"] > 100.0 and st["max_crossing_angle_deg"] < 1.0
    steps = np.abs(np.diff(demo.q_path, axis=0)).max(axis=1)  # per-coordinate C-space step of each S-step
    assert steps[:-1].max() <= st["c_step_rad"] * 1.1 and steps[-1] <= 0.02  # bounded although dq/ds is not


def test_the_cube_figure_leaves_the_backend_alone_and_is_at_most_3_to_1(tmp_path):
    import matplotlib
    from PIL import Image

    before = matplotlib.get_backend()
    matplotlib.use("svg")  # a backend no figure of fluidbench selects
    try:
        (png,) = P.plot_cube_demo(P.cube_root_demo(), tmp_path / "fig07", ("png",))
        assert matplotlib.get_backend() == "svg"
    finally:
        matplotlib.use(before)
    width, height = Image.open(png).size
    assert 2.0 < width / height <= 3.0


def test_workspace_bounds_coarse():
    r = P.cube_workspace_bounds(cell_m=0.1, grid=91, c_grid=25, link_samples=21)
    assert 0.0 < r["inner_cobstacle_share_of_cube"] < 1.0
    assert r["outer_cobstacle_volume_over_cube"] > 2.0 and r["outer_covers_cube_share"] == pytest.approx(1.0)


def test_reproduce_paper_reduced(tmp_path):
    out = P.reproduce_paper(tmp_path / "ref", runs=1, budget_s=0.1, presets=("fluid_paper", "rrtconnect"),
                            formats=("png",), workspace_check=False, n_boot=100)
    assert out == tmp_path / "ref"
    for name in ("runs.parquet", "runs.csv", "paths.parquet", "meta.json", "summary.md", "table.md", "table.csv",
                 "table.tex", "eq7.json"):
        assert (out / name).is_file(), name
    assert not (out / "runs.jsonl").exists()  # keep_store=False
    for stem in ("fig07_rounded_cube", "fig08_free_space", "fig09_walls", "fig10_cspace_walls", "fig11_alt_goal"):
        assert (out / "figures" / f"{stem}.png").stat().st_size > 1000, stem
    runs = pd.read_parquet(out / "runs.parquet")
    assert len(runs) == 3 * 2 and set(runs["preset"]) == {"fluid_paper", "rrtconnect"}
    table = pd.read_csv(out / "table.csv")
    assert list(table["figure"].unique()) == ["Fig. 8", "Figs. 9-10", "Fig. 11", "Fig. 7"]
    text = (out / "table.md").read_text()
    assert "not run" in text and "rounded cube" in text
    alt = table[(table["case"] == "paper_walls / alt_goal") & (table["preset"] == "fluid_paper")].iloc[0]
    assert alt["solved"] == 1  # Fig. 11 (our reading) lies outside the paper's own models, as the paper's success needs
    eq7 = json.loads((out / "eq7.json").read_text())
    assert eq7["demo"]["reached_s_streamline"] and "workspace_bounds" not in eq7

"""fluidbench.analysis.episode_plots: the dynamic figures (success vs speed with Wilson bars, compute per tick vs the
period, time to goal vs speed) on a real folder and synthetic tables; files, determinism, the plotted numbers, the
layout (legends outside the data, at most 3:1), `plot --formats` on a dynamic folder."""

import shutil

import numpy as np
import pytest

from fluidbench.analysis import episode_plots as P
from fluidbench.analysis.report import wilson_interval
from fluidbench.analysis.style import MAX_ASPECT, preset_colors
from fluidbench.cli import main
from tests.analysis.episodes_data import config, table
from tests.analysis.figure_layout import layout_problems

STEMS = ("dynamic-success-vs-speed", "dynamic-compute-vs-period", "dynamic-time-to-goal-vs-speed")


def test_plot_on_a_dynamic_folder_writes_the_figures(dynamic_dir, capsys):
    assert main(["plot", str(dynamic_dir)]) == 0
    printed = capsys.readouterr().out.split()
    expected = [str(dynamic_dir / "figures" / f"{stem}.{fmt}") for stem in STEMS for fmt in ("png", "pdf")]
    assert printed == expected
    for name in expected:
        with open(name, "rb") as handle:
            head = handle.read()
        assert len(head) > 1000 and head[:8].startswith(b"\x89PNG" if name.endswith(".png") else b"%PDF")


def test_figures_are_deterministic(dynamic_dir, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(dynamic_dir, copy, ignore=shutil.ignore_patterns("figures"))
    first = {p.name: p.read_bytes() for p in P.plot_episodes(copy)}
    second = {p.name: p.read_bytes() for p in P.plot_episodes(copy)}
    assert len(first) == 6 and first == second


def _sweep():
    """fluid reactive and two OMPL policies at speed scales 0.5, 1, 2, latency none and measured."""
    rows = []
    for latency in ("none", "measured"):
        for scale, fluid, ompl in ((0.5, 4, 4), (1.0, 3, 4), (2.0, 1, 3)):
            rows.append(config("fluid", "reactive", ["reached"] * fluid + ["collision"] * (4 - fluid),
                               speed_scale=scale, latency=latency, p99=[0.004, 0.008, 0.012, 0.5]))
            rows.append(config("rrtconnect_exact", "on-invalid", ["reached"] * ompl + ["timeout"] * (4 - ompl),
                               speed_scale=scale, latency=latency, p99=0.003, period=0.01))
            rows.append(config("rrtconnect_exact", "every-tick", ["timeout"] * 4, speed_scale=scale, latency=latency))
    return table(*rows)


def test_success_figure_plots_the_wilson_intervals():
    episodes = _sweep()
    fig = P.success_figure(episodes)
    axes = [ax for ax in fig.axes if ax.get_title().startswith("latency")]
    assert [ax.get_title() for ax in axes] == ["latency measured", "latency none"]  # one panel per latency mode
    colors = preset_colors(episodes["preset"].astype(str))
    bars = {c.get_label(): c for c in axes[1].containers}
    assert set(bars) == {"fluid/reactive", "rrtconnect_exact/every-tick", "rrtconnect_exact/on-invalid"}
    fluid = bars["fluid/reactive"]
    line = fluid.lines[0]
    assert np.allclose(line.get_ydata(), [4 / 4, 3 / 4, 1 / 4])
    assert line.get_color() == colors["fluid"] and line.get_linestyle() == "-"
    segments = fluid.lines[2][0].get_segments()
    for segment, k in zip(segments, (4, 3, 1)):
        assert (segment[0][1], segment[1][1]) == pytest.approx(wilson_interval(k, 4))
    assert bars["rrtconnect_exact/on-invalid"].lines[0].get_color() == colors["rrtconnect_exact"]
    assert bars["rrtconnect_exact/on-invalid"].lines[0].get_linestyle() == "--"  # the policy's style


def test_compute_figure_draws_every_episode_and_the_period():
    episodes = _sweep()
    fig = P.compute_figure(episodes)
    ax = next(a for a in fig.axes if a.get_title() == "latency none")
    assert ax.get_yscale() == "log"
    assert any(np.allclose(line.get_ydata(), [0.01, 0.01]) for line in ax.get_lines())  # dt as a line
    texts = [t.get_text() for t in ax.texts]
    assert "p99 <= dt\n6/12" in texts  # fluid: 4 ms and 8 ms in each of 3 scales
    assert "p99 <= dt\n12/12" in texts
    fluid_p99 = [line for line in ax.get_lines() if line.get_marker() == "o" and line.get_linestyle() == "None"]
    assert sorted(np.concatenate([line.get_ydata() for line in fluid_p99])) == sorted([0.004, 0.008, 0.012, 0.5] * 3)


def test_time_to_goal_figure_uses_reached_episodes_only():
    episodes = _sweep()
    fig = P.time_to_goal_figure(episodes)
    ax = next(a for a in fig.axes if a.get_title() == "latency none")
    bars = {c.get_label(): c for c in ax.containers}
    assert np.allclose(bars["fluid/reactive"].lines[0].get_ydata(), [5.15, 5.1, 5.0])  # medians of reached
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["fluid/reactive", "rrtconnect_exact/every-tick (0 reached)", "rrtconnect_exact/on-invalid"]


@pytest.mark.parametrize("make", [P.success_figure, P.compute_figure, P.time_to_goal_figure])
def test_figures_keep_legends_off_the_data_and_within_three_to_one(make):
    fig = make(_sweep())
    assert layout_problems(fig) == []
    box = fig.get_tightbbox(fig.canvas.get_renderer())
    assert box.width / box.height <= MAX_ASPECT


def test_plot_formats_on_a_dynamic_folder(dynamic_dir, tmp_path, capsys):
    copy = tmp_path / "copy"
    shutil.copytree(dynamic_dir, copy, ignore=shutil.ignore_patterns("figures"))
    capsys.readouterr()
    assert main(["plot", str(copy), "--formats", "png"]) == 0
    assert capsys.readouterr().out.split() == [str(copy / "figures" / f"{stem}.png") for stem in STEMS]
    assert main(["plot", str(copy), "--kinds", "rates"]) == 2
    assert "--kinds: applies to a folder written by `fluidbench run`" in capsys.readouterr().err


def test_nothing_to_draw_writes_nothing(tmp_path):
    episodes = table(config("fluid", "reactive", ["error"], p99=float("nan")))
    assert P.plot_compute_vs_period(episodes, tmp_path) == []
    assert P.plot_time_to_goal(episodes, tmp_path) == []
    assert len(P.plot_success_vs_speed(episodes, tmp_path)) == 2

"""fluidbench animate: a GIF of a recorded episode, frame per tick (thinned when long), from trajectories.parquet;
the outcome only in the last frame, the moving obstacles' traces, --fps and --dpi."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from fluidbench.analysis.animate import MAX_FRAMES, animate_episode, episode_figure, load_episode, select_episode
from fluidbench.cli import main
from fluidbench.world.errors import InputError
from tests.conftest import moving_scene

BOX = """
[[obstacles]]
type = "box"
center = [1.6, 0.0]
size = [0.3, 0.3]
[obstacles.motion]
type = "linear"
velocity = [0.0, 0.5]
"""
"""A box sliding past the arm."""


@pytest.fixture(scope="module")
def folder(dynamic_folder):
    scene = moving_scene(BOX, 0.3, [-1.5707963267948966] * 3, [-1.4] * 3, name="slide")
    return dynamic_folder(scene, "--planners", "rrtconnect_exact", "--policies", "on-invalid", "--latency", "none")[1]


def test_a_frame_per_tick_with_the_moving_box(folder, tmp_path):
    trajectory = pd.read_parquet(folder / "trajectories.parquet").iloc[0]
    ticks = len(trajectory["t"])
    gif = animate_episode(folder, "slide/q/rrtconnect_exact/on-invalid/0", tmp_path / "a.gif")
    frames = Image.open(gif)
    assert frames.n_frames == ticks  # every recorded tick, the last state included
    first, last = np.asarray(frames.convert("RGB")), None
    frames.seek(frames.n_frames - 1)
    last = np.asarray(frames.convert("RGB"))
    assert first.shape == last.shape and (first != last).any()  # the box (and the arm) moved between the frames


def test_thinning_and_the_command(folder, tmp_path, capsys):
    ticks = len(pd.read_parquet(folder / "trajectories.parquet").iloc[0]["t"])
    gif = animate_episode(folder, None, tmp_path / "b.gif", every=7)
    assert Image.open(gif).n_frames == len(range(0, ticks, 7)) + (0 if (ticks - 1) % 7 == 0 else 1)
    assert MAX_FRAMES >= 100
    assert main(["animate", str(folder), "--out", str(tmp_path / "c.gif")]) == 0
    assert capsys.readouterr().out.strip().endswith("c.gif") and (tmp_path / "c.gif").stat().st_size > 1000


def test_bad_episode_names_are_one_line_errors(folder, tmp_path, capsys):
    episodes = pd.read_parquet(folder / "episodes.parquet")
    with pytest.raises(InputError, match="no episode 'slide/q/fluid/reactive/0'"):
        select_episode(episodes, "slide/q/fluid/reactive/0")
    with pytest.raises(InputError, match="expected problem/query/preset/policy/run"):
        select_episode(episodes, "slide/q")
    assert main(["animate", str(folder), "--episode", "slide/q/x/y/z"]) == 2
    assert "run must be an integer" in capsys.readouterr().err
    assert main(["animate", str(tmp_path)]) == 2  # not an episodes folder
    assert "not an episodes folder" in capsys.readouterr().err


def test_each_frame_draws_the_obstacles_at_its_tick(folder, tmp_path, monkeypatch):
    import fluidbench.analysis.animate as A

    drawn = []
    real = A.draw_obstacles
    monkeypatch.setattr(A, "draw_obstacles", lambda ax, obstacles, extent: (drawn.append(obstacles[0].center),
                                                                           real(ax, obstacles, extent)))
    animate_episode(folder, None, tmp_path / "d.gif", every=1)
    times = np.asarray(pd.read_parquet(folder / "trajectories.parquet").iloc[0]["t"], dtype=float)
    centres = np.array(drawn[-len(times):])  # matplotlib may draw frame 0 once more before saving
    np.testing.assert_allclose(centres[:, 0], 1.6)
    np.testing.assert_allclose(centres[:, 1], 0.5 * times, atol=1e-12)  # linear motion: p0 + v t


def _texts(fig) -> str:
    return "\n".join(t.get_text() for t in fig.axes[0].texts)


def test_the_outcome_shows_at_the_end_and_the_box_leaves_a_trace(folder):
    episode = load_episode(folder, "slide/q/rrtconnect_exact/on-invalid/0")
    last = len(episode.times) - 1
    picks = [0, last // 2, last]
    fig, draw = episode_figure(episode, picks)  # the figure holds frame 0
    assert "running" in _texts(fig) and "outcome" not in _texts(fig)
    draw(1)
    assert "running" in _texts(fig) and "outcome" not in _texts(fig)
    draw(2)
    assert f"outcome: {episode.row['outcome']}" in _texts(fig) and "running" not in _texts(fig)
    (trace,) = [line for line in fig.axes[0].get_lines() if line.get_gid() == "obstacle trace"]
    np.testing.assert_allclose(trace.get_xdata(), 1.6)  # the box's centre, p0 + v t, up to the last tick
    np.testing.assert_allclose(trace.get_ydata(), 0.5 * episode.times, atol=1e-12)
    assert "obstacle trace" in [t.get_text() for t in fig.legends[0].get_texts()]


def test_fps_and_dpi(folder, tmp_path, capsys):
    gif = animate_episode(folder, None, tmp_path / "e.gif", every=10_000, fps=4, dpi=50)
    image = Image.open(gif)
    assert image.n_frames == 2 and image.size == (280, 210)  # the first and the last state, 5.6 x 4.2 in at 50 dpi
    assert image.info["duration"] == 250  # ms per frame
    with pytest.raises(InputError, match="--fps: must be a number > 0"):
        animate_episode(folder, None, tmp_path / "f.gif", fps=0)
    assert main(["animate", str(folder), "--out", str(tmp_path / "g.gif"), "--dpi", "-1"]) == 2
    assert "--dpi: must be a number > 0" in capsys.readouterr().err


SHAPES_SCENE = """
name = "shapes"
family = "dynamic-test"
[arm]
links = [1.0, 1.0, 1.0]
[[obstacles]]
type = "disk"
center = [1.6, 0.0]
radius = 0.2
[obstacles.motion]
type = "linear"
velocity = [0.0, 0.5]
[[obstacles]]
type = "polygon"
vertices = [[-2.0, 1.0], [-1.4, 1.0], [-1.4, 1.6], [-1.7, 1.3], [-2.0, 1.6]]
[obstacles.motion]
type = "linear"
velocity = [0.2, 0.0]
yaw_rate = 1.0
[dynamics]
horizon = 0.3
[[queries]]
name = "q"
start = [-1.5707963267948966, -1.5707963267948966, -1.5707963267948966]
goal = [-1.4, -1.4, -1.4]
"""


def test_a_moving_disk_and_a_turning_polygon_are_animated_with_their_traces(tmp_path):
    """An episode among a moving disk and a turning non-convex polygon (the replanning policy re-poses both in its
    checker every tick): every frame drawn, the traces follow the disk's centre and the polygon's centroid."""
    (tmp_path / "shapes.toml").write_text(SHAPES_SCENE)
    out = tmp_path / "out"
    assert main(["dynamic", "--problems", str(tmp_path / "shapes.toml"), "--planners", "rrtconnect_exact",
                 "--policies", "on-invalid", "--latency", "none", "--out", str(out)]) == 0
    episode = load_episode(out, "shapes/q/rrtconnect_exact/on-invalid/0")
    assert episode.row["outcome"] != "error", episode.row.to_dict()
    gif = animate_episode(out, None, tmp_path / "s.gif")
    assert Image.open(gif).n_frames == len(episode.times)
    fig, draw = episode_figure(episode, [0, len(episode.times) - 1])
    draw(1)
    disk, polygon = [line for line in fig.axes[0].get_lines() if line.get_gid() == "obstacle trace"]
    np.testing.assert_allclose(disk.get_xdata(), 1.6)
    np.testing.assert_allclose(disk.get_ydata(), 0.5 * episode.times, atol=1e-12)
    centroid = np.asarray(episode.problem.obstacles[1].centroid)
    np.testing.assert_allclose(polygon.get_xdata(), centroid[0] + 0.2 * episode.times, atol=1e-12)
    np.testing.assert_allclose(polygon.get_ydata(), centroid[1], atol=1e-12)
    assert len(fig.axes[0].patches) == 2

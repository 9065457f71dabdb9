"""fluidbench animate: a GIF of a recorded episode, frame per tick (thinned when long), from trajectories.parquet."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from fluidbench.analysis.animate import MAX_FRAMES, animate_episode, select_episode
from fluidbench.cli import main
from fluidbench.world.errors import InputError

SCENE = """
name = "slide"
family = "dynamic-test"
[arm]
links = [1.0, 1.0, 1.0]
[[obstacles]]
type = "box"
center = [1.6, 0.0]
size = [0.3, 0.3]
[obstacles.motion]
type = "linear"
velocity = [0.0, 0.5]
[dynamics]
horizon = 0.3
[[queries]]
name = "q"
start = [-1.5707963267948966, -1.5707963267948966, -1.5707963267948966]
goal = [-1.4, -1.4, -1.4]
"""


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    root = tmp_path_factory.mktemp("anim")
    (root / "slide.toml").write_text(SCENE)
    out = root / "out"
    assert main(["dynamic", "--problems", str(root / "slide.toml"), "--planners", "rrtconnect_exact",
                 "--policies", "on-invalid", "--latency", "none", "--out", str(out)]) == 0
    return out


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

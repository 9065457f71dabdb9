"""``fluidbench animate DIR``: a GIF of one recorded episode of ``fluidbench dynamic`` (docs/dynamic.md).

Every frame is one recorded tick (or every ``every``-th one): the obstacles at that tick's time (their motions at the
episode's speed scale) with the path each moving one has swept so far (faint: a box's centre, a wall's point nearest
the base), the arm at its recorded state, the goal pose as a dashed ghost, the end effector's trace so far and a clock
("running" until the last frame, which shows the outcome). The states come from DIR/trajectories.parquet, exactly
what the collision judge saw; the problem from the file meta.json names. Written with matplotlib's PillowWriter
(Pillow is matplotlib's own dependency) from a figure of its own (no pyplot: a notebook's backend is left alone).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from fluidbench.analysis.plots import draw_obstacles, frame_axes
from fluidbench.analysis.style import RC, new_figure, styled
from fluidbench.world.errors import InputError
from fluidbench.world.problem import Problem, load_problems

MAX_FPS = 50.0
"""GIF frame rate cap, frames/s (a 100 Hz episode plays at half speed unless ``every`` >= 2)."""
MAX_FRAMES = 300
"""Without ``every``, ticks are thinned to at most this many frames (a 20 s episode at 100 Hz has 2000 ticks)."""

DPI = 100
"""Default GIF resolution, dots per inch of the 5.6 x 4.2 inch figure."""
TRACE_COLOR = "0.3"
"""Colour of the obstacle traces (drawn faint)."""

__all__ = ["Episode", "animate_episode", "episode_figure", "load_episode", "select_episode"]


def select_episode(episodes: pd.DataFrame, spec: str | None, where: str = "--episode") -> pd.Series:
    """The episode named ``problem/query/preset/policy/run`` (the first such row, lowest speed scale), or the first
    episode when spec is None; InputError naming the choices otherwise."""
    if episodes.empty:
        raise InputError(where, "episode", "the folder holds no episodes")
    if spec is None:
        return episodes.iloc[0]
    parts = str(spec).split("/")
    if len(parts) != 5:
        raise InputError("command line", where, f"expected problem/query/preset/policy/run, got {spec!r}")
    problem, query, preset, policy, run = parts
    try:
        run_index = int(run)
    except ValueError:
        raise InputError("command line", where, f"run must be an integer, got {run!r}") from None
    hit = episodes[(episodes["problem"] == problem) & (episodes["query"] == query) & (episodes["preset"] == preset)
                   & (episodes["policy"] == policy) & (episodes["run"].astype(int) == run_index)]
    if hit.empty:
        known = ", ".join(sorted({f"{r.problem}/{r.query}/{r.preset}/{r.policy}/{int(r.run)}"
                                  for r in episodes.itertuples()})[:8])
        raise InputError("command line", where, f"no episode {spec!r} (some: {known})")
    return hit.sort_values("speed_scale").iloc[0]


def _problem(result_dir: Path, name: str) -> Problem:
    meta = json.loads((result_dir / "meta.json").read_text(encoding="utf-8"))
    entry = meta.get("problems", {}).get(name, {})
    file = entry.get("file") if isinstance(entry, dict) else None
    if not file or not Path(file).is_file():
        raise InputError(result_dir / "meta.json", f"problems.{name}.file", "the episode's problem file is missing")
    return next(p for p in load_problems([Path(file)]) if p.name == name)


@dataclass(frozen=True)
class Episode:
    """One recorded episode: its episodes-table row, problem, tick times (s) and arm states (rad, one row a tick)."""

    row: pd.Series
    problem: Problem
    times: np.ndarray
    states: np.ndarray


def load_episode(result_dir: str | Path, episode: str | None = None) -> Episode:
    """The episode named ``problem/query/preset/policy/run`` (default: the first) of a `fluidbench dynamic` folder;
    InputError for a folder that is not one or an episode without a trajectory."""
    result_dir = Path(result_dir)
    for name in ("episodes.parquet", "trajectories.parquet", "meta.json"):
        if not (result_dir / name).is_file():
            raise InputError(result_dir, name, "not an episodes folder (run `fluidbench dynamic --out DIR` first)")
    row = select_episode(pd.read_parquet(result_dir / "episodes.parquet"), episode)
    trajectories = pd.read_parquet(result_dir / "trajectories.parquet")
    key = ("problem", "query", "preset", "policy", "latency", "speed_scale", "run")
    mask = np.ones(len(trajectories), dtype=bool)
    for column in key:
        mask &= (trajectories[column] == row[column]).to_numpy()
    if not mask.any():
        raise InputError(result_dir / "trajectories.parquet", "q", "the episode has no recorded trajectory")
    record = trajectories[mask].iloc[0]
    return Episode(row=row, problem=_problem(result_dir, str(row["problem"])),
                   times=np.asarray(record["t"], dtype=float),
                   states=np.vstack([np.asarray(q, dtype=float) for q in record["q"]]))


def obstacle_traces(episode: Episode) -> list[np.ndarray]:
    """Per moving obstacle, its kind's ``trace_point`` (a box's or disk's centre, a polygon's centroid, a wall's
    point nearest the base) at every recorded tick: (ticks, 2) arrays, m."""
    scale = float(episode.row["speed_scale"])
    moving = [i for i, m in enumerate(episode.problem.moving) if m.motion is not None]
    poses = [episode.problem.obstacles_at(t, scale) for t in episode.times]
    return [np.array([pose[i].trace_point for pose in poses]) for i in moving]


@styled
def episode_figure(episode: Episode, picks: Sequence[int]) -> tuple[Figure, Callable[[int], None]]:
    """The animation's figure and the function that draws its frame i (tick picks[i]); the legend is right of the
    workspace, the clock inside it says "running" until the last frame, which gives the outcome."""
    row, problem, times, states = episode.row, episode.problem, episode.times, episode.states
    arm = problem.arm
    extent = arm.reach * 1.1
    tips = arm.end_effector(states)
    goal_joints = arm.joint_positions(problem.query(str(row["query"])).goal)
    traces = obstacle_traces(episode)
    scale = float(row["speed_scale"])
    fig = new_figure(5.6, 4.2)
    ax = fig.add_subplot()
    handles = [Line2D([], [], color="tab:blue", marker="o", ms=3, lw=2.5, label="arm"),
               Line2D([], [], color="tab:green", ls="--", lw=1.5, label="goal"),
               Line2D([], [], color="tab:orange", lw=1, label="end effector")]
    handles += [Line2D([], [], color=TRACE_COLOR, lw=1, alpha=0.5, label="obstacle trace")] if traces else []
    fig.legend(handles=handles, loc="outside right upper")
    label = f"{row['problem']} / {row['query']}:\n{row['preset']} ({row['policy']}, latency {row['latency']})"

    def draw(frame: int) -> None:
        k = picks[frame]
        ax.clear()
        draw_obstacles(ax, problem.obstacles_at(times[k], scale), extent)
        for trace in traces:
            ax.plot(trace[: k + 1, 0], trace[: k + 1, 1], color=TRACE_COLOR, lw=1, alpha=0.5, gid="obstacle trace")
        ax.plot(goal_joints[:, 0], goal_joints[:, 1], "--", color="tab:green", lw=1.5)
        ax.plot(tips[: k + 1, 0], tips[: k + 1, 1], color="tab:orange", lw=1)
        joints = arm.joint_positions(states[k])
        ax.plot(joints[:, 0], joints[:, 1], "-o", color="tab:blue", lw=2.5, ms=3)
        frame_axes(ax, extent)
        ax.set_title(label)
        status = f"outcome: {row['outcome']}" if frame == len(picks) - 1 else "running"
        ax.text(0.02, 0.97, f"t = {times[k]:.2f} s  (speed x{scale:g})\n{status}", transform=ax.transAxes,
                va="top", family="monospace", bbox={"fc": "white", "ec": "none", "alpha": 0.7})

    draw(0)
    fig.canvas.draw()
    fig.set_layout_engine("none")  # the layout of the first frame holds for all (frames must not shift)
    return fig, draw


def animate_episode(result_dir: str | Path, episode: str | None = None, out: str | Path | None = None,
                    every: int | None = None, fps: float | None = None, dpi: float = DPI) -> Path:
    """Write the GIF of one episode (default: the first) and return its path (default DIR/figures/NAME.gif).

    every: a frame every ``every`` ticks (default: 1, or more so that at most MAX_FRAMES frames are drawn); the last
    recorded state is always the last frame. fps: frames per second (default: real time, at most MAX_FPS).
    dpi: dots per inch of the 5.6 x 4.2 inch frames."""
    if every is not None and (isinstance(every, bool) or not isinstance(every, int) or every < 1):
        raise InputError("command line", "--every", f"must be an integer >= 1, got {every!r}")
    for flag, value in (("--fps", fps), ("--dpi", dpi)):
        if value is not None and not (isinstance(value, (int, float)) and 0 < value < math.inf):
            raise InputError("command line", flag, f"must be a number > 0, got {value!r}")
    recorded = load_episode(result_dir, episode)
    row, times = recorded.row, recorded.times
    every = every or max(1, math.ceil(len(times) / MAX_FRAMES))
    picks = list(range(0, len(times), every))
    if picks[-1] != len(times) - 1:
        picks.append(len(times) - 1)  # the last state (goal, collision or horizon) is always shown
    period = float(row["period_s"]) * every
    if fps is None:
        fps = min(MAX_FPS, 1.0 / period) if period > 0 and math.isfinite(period) else 10.0
    target = Path(out) if out is not None else Path(result_dir) / "figures" / (
        f"{row['problem']}.{row['query']}.{row['preset']}.{row['policy']}.{int(row['run'])}.gif")
    fig, draw = episode_figure(recorded, picks)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        from matplotlib.animation import FuncAnimation, PillowWriter

        with matplotlib.rc_context(RC):
            FuncAnimation(fig, draw, frames=len(picks)).save(str(target), writer=PillowWriter(fps=fps), dpi=dpi)
    except OSError as error:
        raise InputError(target, "--out", f"cannot write: {error.strerror or error}") from None
    return target

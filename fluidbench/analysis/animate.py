"""``fluidbench animate DIR``: a GIF of one recorded episode of ``fluidbench dynamic`` (docs/dynamic.md).

Every frame is one recorded tick (or every ``every``-th one): the obstacles at that tick's time (their motions at the
episode's speed scale), the arm at its recorded state, the goal pose as a dashed ghost, the end effector's trace so
far and a clock with the outcome. The states come from DIR/trajectories.parquet, exactly what the collision judge saw;
the problem from the file meta.json names. Written with matplotlib's PillowWriter (Pillow is matplotlib's own
dependency).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from fluidbench.analysis.plots import draw_obstacles, frame_axes, plt  # plots selects the Agg backend
from fluidbench.world.errors import InputError
from fluidbench.world.problem import Problem, load_problems

MAX_FPS = 50.0
"""GIF frame rate cap, frames/s (a 100 Hz episode plays at half speed unless ``every`` >= 2)."""
MAX_FRAMES = 300
"""Without ``every``, ticks are thinned to at most this many frames (a 20 s episode at 100 Hz has 2000 ticks)."""

__all__ = ["animate_episode", "select_episode"]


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


def animate_episode(result_dir: str | Path, episode: str | None = None, out: str | Path | None = None,
                    every: int | None = None) -> Path:
    """Write the GIF of one episode (default: the first) and return its path (default DIR/figures/NAME.gif).

    every: a frame every ``every`` ticks (default: 1, or more so that at most MAX_FRAMES frames are drawn); the last
    recorded state is always the last frame."""
    result_dir = Path(result_dir)
    for name in ("episodes.parquet", "trajectories.parquet", "meta.json"):
        if not (result_dir / name).is_file():
            raise InputError(result_dir, name, "not an episodes folder (run `fluidbench dynamic --out DIR` first)")
    if every is not None and (isinstance(every, bool) or not isinstance(every, int) or every < 1):
        raise InputError("command line", "--every", f"must be an integer >= 1, got {every!r}")
    row = select_episode(pd.read_parquet(result_dir / "episodes.parquet"), episode)
    trajectories = pd.read_parquet(result_dir / "trajectories.parquet")
    key = ("problem", "query", "preset", "policy", "latency", "speed_scale", "run")
    mask = np.ones(len(trajectories), dtype=bool)
    for column in key:
        mask &= (trajectories[column] == row[column]).to_numpy()
    if not mask.any():
        raise InputError(result_dir / "trajectories.parquet", "q", "the episode has no recorded trajectory")
    record = trajectories[mask].iloc[0]
    times = np.asarray(record["t"], dtype=float)
    states = np.vstack([np.asarray(q, dtype=float) for q in record["q"]])
    problem = _problem(result_dir, str(row["problem"]))
    goal = problem.query(str(row["query"])).goal
    scale = float(row["speed_scale"])
    every = every or max(1, math.ceil(len(times) / MAX_FRAMES))
    picks = list(range(0, len(times), every))
    if picks[-1] != len(times) - 1:
        picks.append(len(times) - 1)  # the last state (goal, collision or horizon) is always shown

    arm = problem.arm
    extent = arm.reach * 1.1
    tips = arm.end_effector(states)
    goal_joints = arm.joint_positions(goal)
    fig, ax = plt.subplots(figsize=(5.0, 5.0))
    label = f"{row['problem']} / {row['query']}: {row['preset']} ({row['policy']}, latency {row['latency']})"

    def draw(frame: int) -> None:
        k = picks[frame]
        ax.clear()
        draw_obstacles(ax, problem.obstacles_at(times[k], scale), extent)
        ax.plot(goal_joints[:, 0], goal_joints[:, 1], "--", color="tab:green", lw=1.5, label="goal")
        ax.plot(tips[: k + 1, 0], tips[: k + 1, 1], color="tab:orange", lw=1, label="end effector")
        joints = arm.joint_positions(states[k])
        ax.plot(joints[:, 0], joints[:, 1], "-o", color="tab:blue", lw=2.5, ms=3, label="arm")
        frame_axes(ax, extent)
        ax.set_title(label, fontsize=8)
        ax.text(0.02, 0.97, f"t = {times[k]:.2f} s  (speed x{scale:g})\noutcome: {row['outcome']}", transform=ax.transAxes,
                va="top", fontsize=8, family="monospace")
        ax.legend(loc="lower right", fontsize=7)

    period = float(row["period_s"]) * every
    fps = min(MAX_FPS, 1.0 / period) if period > 0 and math.isfinite(period) else 10.0
    target = Path(out) if out is not None else result_dir / "figures" / (
        f"{row['problem']}.{row['query']}.{row['preset']}.{row['policy']}.{int(row['run'])}.gif")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        from matplotlib.animation import FuncAnimation, PillowWriter

        FuncAnimation(fig, draw, frames=len(picks)).save(str(target), writer=PillowWriter(fps=fps))
    except OSError as error:
        raise InputError(target, "--out", f"cannot write: {error.strerror or error}") from None
    finally:
        plt.close(fig)
    return target

"""Figures: the arm drawn as frames along a path over the workspace obstacles."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from fluidbench.metrics import resample  # noqa: E402
from fluidbench.problem import Problem  # noqa: E402
from fluidbench.scene import Box, Wall  # noqa: E402


def _draw_obstacles(ax: plt.Axes, problem: Problem, extent: float) -> None:
    for obstacle in problem.obstacles:
        if isinstance(obstacle, Wall):
            n = obstacle.unit_normal
            p = np.asarray(obstacle.point, float)
            t = np.array([-n[1], n[0]])
            far = 4.0 * extent
            corners = [p + far * t, p - far * t, p - far * t - far * n, p + far * t - far * n]
            ax.add_patch(Polygon(corners, closed=True, color="0.75", zorder=0))
            ax.plot(*np.stack([p + far * t, p - far * t]).T, "k--", lw=0.8)
        elif isinstance(obstacle, Box):
            c, (w, h), a = np.asarray(obstacle.center), obstacle.size, obstacle.yaw
            rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
            local = np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) / 2.0
            ax.add_patch(Polygon(c + local @ rot.T, closed=True, color="0.6", zorder=0))


def plot_arm_frames(problem: Problem, path: np.ndarray, out: Path, frames: int = 6, title: str = "") -> Path:
    """Draw `frames` arm poses equally spaced in C-space arc length along the path (start light, goal dark)."""
    arm = problem.arm
    dense = resample(np.asarray(path, float), 0.01)
    picks = dense[np.linspace(0, len(dense) - 1, frames).round().astype(int)]
    extent = arm.reach * 1.1
    fig, ax = plt.subplots(figsize=(5, 5))
    _draw_obstacles(ax, problem, extent)
    tips = arm.end_effector(dense)
    ax.plot(tips[:, 0], tips[:, 1], color="tab:orange", lw=1, label="end effector")
    for i, q in enumerate(picks):
        joints = arm.joint_positions(q)
        shade = 0.25 + 0.75 * i / max(frames - 1, 1)
        ax.plot(joints[:, 0], joints[:, 1], "-o", color=plt.cm.Blues(shade), lw=2.5, ms=3, label=f"t{i}")
    ax.set_xlim(-extent, extent)
    ax.set_ylim(-extent, extent)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or problem.name)
    ax.legend(loc="lower right", fontsize=7)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return out

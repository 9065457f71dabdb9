"""PlanarArm: link lengths, link width and forward kinematics of the link segments (absolute angles)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PlanarArm:
    """An N-link planar arm with its base at the origin.

    links: link lengths, metres. width: link thickness, metres. Configurations are absolute link angles
    theta_i (radians, from the +x axis), so joint j sits at sum_{i<=j} l_i (cos theta_i, sin theta_i).
    """

    links: tuple[float, ...]
    width: float = 0.04

    def __post_init__(self) -> None:
        object.__setattr__(self, "links", tuple(float(l) for l in self.links))
        if len(self.links) < 2:
            raise ValueError("an arm needs 2 or more links")
        if not all(np.isfinite(l) and l > 0 for l in self.links):
            raise ValueError("link lengths must be finite and positive")
        if not (np.isfinite(self.width) and self.width > 0):
            raise ValueError("link width must be finite and positive")

    @property
    def dof(self) -> int:
        """Number of joints (= links)."""
        return len(self.links)

    @property
    def reach(self) -> float:
        """Largest distance of the tip from the base, metres."""
        return float(sum(self.links))

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """Positions of base, joints and tip, metres: shape (..., dof + 1, 2) for q of shape (..., dof)."""
        q = np.asarray(q, dtype=float)
        steps = np.stack([np.cos(q), np.sin(q)], axis=-1) * np.asarray(self.links)[:, None]
        base = np.zeros(q.shape[:-1] + (1, 2))
        return np.concatenate([base, np.cumsum(steps, axis=-2)], axis=-2)

    def segments(self, q: np.ndarray) -> np.ndarray:
        """Link segments as (start, end) points, metres: shape (..., dof, 2, 2)."""
        p = self.joint_positions(q)
        return np.stack([p[..., :-1, :], p[..., 1:, :]], axis=-2)

    def end_effector(self, q: np.ndarray) -> np.ndarray:
        """Tip position, metres: shape (..., 2)."""
        return self.joint_positions(q)[..., -1, :]

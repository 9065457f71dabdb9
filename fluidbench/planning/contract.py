"""The planner contract every planner (OMPL's and the fluid one) is used through by the harness (docs/planners.md,
"The contract").

- :class:`Planner`: ``from_params(name, params)`` builds it from a preset, ``setup(problem)`` does the per-problem work
  (timed as setup_s), ``solve(query, budget_s, seed)`` returns a :class:`PlanResult`. Solves are *independent*: the
  harness reuses one set-up planner for every query and run of a problem (a shared setup), so a solve's result may
  depend only on the problem given to setup, the query, the budget and the seed, never on earlier solves.
- Optional abilities, each a runtime-checkable protocol the harness tests with ``isinstance`` (never ``hasattr``):
  :class:`Reposable` (the obstacles can be re-posed: a moving scene's snapshot) and :class:`Reactive` (a direction of
  motion at any state, for closed-loop episodes, docs/dynamic.md). A planner has an ability by having its methods.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from fluidbench.world.problem import Problem, Query
    from fluidbench.world.scene import Obstacle


class Status(enum.IntEnum):
    """Outcome of one solve; the same values as ompl.base.PlannerStatus."""

    UNKNOWN = 0
    INVALID_START = 1
    INVALID_GOAL = 2
    UNRECOGNIZED_GOAL_TYPE = 3
    TIMEOUT = 4
    APPROXIMATE_SOLUTION = 5
    EXACT_SOLUTION = 6
    CRASH = 7
    ABORT = 8
    INFEASIBLE = 9

    def __str__(self) -> str:
        """The name (``EXACT_SOLUTION``), as in the ``status`` column, not the number."""
        return self.name

    def __format__(self, spec: str) -> str:
        """f"{status}" is the name too; a numeric format spec (f"{status:d}") formats the number."""
        return self.name if not spec else format(self.value, spec)


@dataclass(frozen=True)
class PlanResult:
    """What a planner returns from one solve.

    path: (n, dof) waypoints in radians, start first, goal last (a partial path on failure), or None.
    first_solution_s: planner-reported time of the first solution, seconds (anytime planners), or None.
    progress: (time_s, best_cost) samples recorded during solve, may be empty.
    info: planner-specific counters (iterations, graph states, integration steps).
    message: why it failed, in words.
    """

    status: Status
    path: np.ndarray | None = None
    first_solution_s: float | None = None
    progress: list[tuple[float, float]] = field(default_factory=list)
    info: dict[str, float] = field(default_factory=dict)
    message: str = ""

    @property
    def solved(self) -> bool:
        """True only for an exact solution."""
        return self.status == Status.EXACT_SOLUTION

    def __repr__(self) -> str:
        """One readable line: the status by name, the path's shape instead of its numbers."""
        path = "None" if self.path is None else "x".join(str(n) for n in np.shape(self.path)) + " waypoints"
        parts = [f"status={self.status.name}", f"path={path}"]
        if self.first_solution_s is not None:
            parts.append(f"first_solution_s={self.first_solution_s:.4g}")
        if self.progress:
            parts.append(f"progress={len(self.progress)} samples")
        if self.info:
            parts.append("info={" + ", ".join(f"{k}: {v:g}" if isinstance(v, (int, float)) else f"{k}: {v!r}"
                                              for k, v in self.info.items()) + "}")
        if self.message:
            parts.append(f"message={self.message!r}")
        return f"PlanResult({', '.join(parts)})"


class Planner(Protocol):
    """The contract: built from a preset, per-problem setup (timed as setup_s), then one solve per query and run.

    ``from_params(name, params)``: the planner of the preset ``name`` with its ``[params]`` table (ValueError or
    TypeError naming a bad param: the registry reports it with the preset's file); a class without it is built as
    ``Class(**params)``. ``name``: the preset name (the ``preset`` column). ``solve`` must be independent of earlier
    solves on the same set-up planner (the module docstring): same problem, query, budget and seed, same result
    (apart from timings for a planner that runs to its budget); it draws every random number from ``seed``.
    """

    name: str

    @classmethod
    def from_params(cls, name: str, params: dict[str, Any]) -> Planner: ...

    def setup(self, problem: Problem) -> None: ...

    def solve(self, query: Query, budget_s: float, seed: int) -> PlanResult: ...


@runtime_checkable
class Reposable(Protocol):
    """Ability: the obstacles this planner plans against can be re-posed after setup (the same obstacles, same kinds
    and sizes, new poses: a moving scene's snapshot, docs/dynamic.md); the replanning policies use it."""

    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> float:
        """Re-pose the obstacles; returns the wall time the update took, s (part of a tick's compute time)."""
        ...


@runtime_checkable
class Reactive(Reposable, Protocol):
    """Ability: a direction of motion at any state towards a goal, from obstacle models that can be re-posed
    (:class:`Reposable`); closed-loop episodes run such a planner reactively (docs/dynamic.md, policy
    ``reactive``). ``models`` is None with the reason in ``not_applicable`` when a pose cannot be modelled."""

    def direction(self, q: np.ndarray, goal: np.ndarray,
                  origin: np.ndarray | None = None) -> tuple[np.ndarray, float]:
        """The unit direction at q (rad) of the flow from origin (default q) to goal, and the smallest model
        distance (rad; < 0 inside a model); a zero vector at a stagnation point."""
        ...

    def distances(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each model's distance at q (rad; < 0 inside) and its gradient (one row per model)."""
        ...

"""Reference labels of a query: `solvable`, `witness` and `tier` (docs/problems.md, "Witnesses and tiers").

The generator (`fluidbench problems generate`) and `fluidbench problems label` label queries the same way:
1. the straight segment start -> goal valid at the strict resolution (resolution_rad / 10): solvable, tier
   `trivial`, witness [start, goal];
2. else the reference planner, og.RRTConnect with the compiled exact checker and motions checked at the strict
   resolution, seeded `seed` (1 by default), within a budget of planner iterations (100000 by default, ~10 s):
   no path means `solvable = false` (no witness, no tier). A path means solvable; `seeds` seeds from `seed` on
   each give a path shortened by OMPL's PathSimplifier until nothing improves (checked at the strict resolution
   too), and the shortest one that FCL accepts at the strict resolution is the witness; the tier follows from it
   (:func:`fluidbench.world.difficulty.tier_of`).
Every step is seeded and ends after a count, not a time (iterations, first solution, simplifier to convergence),
so the same query always gets the same labels, byte for byte, on any machine. Angles rad.
"""

from __future__ import annotations

import itertools
import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from fluidbench.planning.ompl.space import (
    from_path_geometric,
    make_problem_definition,
    make_space_information,
    path_length_objective,
    simplify_path,
)
from fluidbench.world.difficulty import Tier, detour_ratio, query_tier, straight_end, straight_valid, tier_of
from fluidbench.world.problem import Problem, Query, write_problem
from fluidbench.world.witness import STRICT_FACTOR, witness_error


@dataclass(frozen=True)
class Reference:
    """The reference planner's settings: `iterations` RRTConnect iterations per solve (a budget that does not depend
    on the machine's speed; ~100 us each at the strict resolution); `seeds` solves per solvable query, seeded
    `seed`, `seed` + 1, ... (the first one decides solvability)."""

    iterations: int = 100_000
    seeds: int = 10
    seed: int = 1

    def __post_init__(self) -> None:
        for name, value in (("iterations", self.iterations), ("seeds", self.seeds), ("seed", self.seed)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"the reference's {name} must be an integer >= 1, got {value!r}")


@dataclass(frozen=True)
class Label:
    """A query's labels: solvable, and for a solvable one its tier and witness ((n, dof), rad)."""

    solvable: bool
    tier: Tier | None = None
    witness: np.ndarray | None = None

    def fields(self) -> dict[str, Any]:
        """The query fields of a problem file (docs/problems.md), as the TOML writer takes them."""
        out: dict[str, Any] = {"solvable": self.solvable}
        if self.solvable:
            out["tier"] = str(self.tier)
            out["witness"] = [[float(x) for x in q] for q in self.witness]
        return out


class Labeller:
    """Labels queries of one problem with the reference planner (its space set up once per problem)."""

    def __init__(self, problem: Problem, reference: Reference = Reference()) -> None:
        self.problem = problem
        self.reference = reference
        self.strict = problem.resolution_rad / STRICT_FACTOR
        self._si = make_space_information(problem, self.strict, "exact")
        self._objective = path_length_objective(self._si)

    def _solve(self, query: Query, seed: int) -> np.ndarray | None:
        """og.RRTConnect's first path (rad), or None within the reference's iterations, OMPL seeded ``seed``."""
        pdef = make_problem_definition(self._si, query, self._objective, cost_threshold=math.inf)
        ou.RNG.setSeed(seed)
        planner = og.RRTConnect(self._si)
        planner.setProblemDefinition(pdef)
        planner.setup()
        polls = itertools.count(1)
        limit = self.reference.iterations
        planner.solve(ob.PlannerTerminationCondition(lambda: next(polls) > limit))
        if not pdef.hasExactSolution():
            return None
        return from_path_geometric(pdef.getSolutionPath(), self._si, start=query.start)

    def label(self, start: np.ndarray, goal: np.ndarray) -> Label:
        """The labels of the query start -> goal (rad; both valid states of the problem)."""
        problem, wrap = self.problem, self.problem.bounds.wrap
        if straight_valid(problem.scene, start, goal, wrap, self.strict):
            return Label(True, Tier.TRIVIAL, np.array([start, straight_end(start, goal, wrap)]))
        query = Query("reference", start, goal)
        best: tuple[float, np.ndarray] | None = None  # (detour ratio, path)
        first = self.reference.seed
        for seed in range(first, first + self.reference.seeds):
            raw = self._solve(query, seed)
            if raw is None:
                if seed == first:
                    return Label(False)
                continue
            path = simplify_path(problem, raw, None, seed=seed, si=self._si)
            accepted = witness_error(path, start, goal, problem.bounds.lower, problem.bounds.upper, wrap,
                                     problem.scene, self.strict) is None
            detour = detour_ratio(path, start, goal, wrap)
            if accepted and (best is None or detour < best[0]):
                best = detour, path
        if best is None:
            return Label(False)
        return Label(True, tier_of(False, best[0]), best[1])


@dataclass(frozen=True)
class FileLabels:
    """What `fluidbench problems label` did to one file: queries labelled, and the solvable ones it found no
    witness for (labelled solvable by the file, so left as they are)."""

    path: Path
    labelled: int
    no_witness: tuple[str, ...] = ()


def needs_labels(query: Query) -> bool:
    """Whether a query lacks labels: no `solvable`, or solvable without its witness or tier."""
    return query.solvable is None or (query.solvable and (query.witness is None or query.tier is None))


def label_file(problem: Problem, reference: Reference = Reference(),
               progress: Callable[[], None] | None = None) -> FileLabels:
    """Add `solvable`, `witness` and `tier` to the queries of ``problem``'s file that lack them and write it back in
    place (tomli_w; comments other than the leading ones are not kept); nothing is written when nothing changes.
    A `[random_queries]` table is replaced by the queries it generates (the same names and states). A query with
    a witness gets the tier of that witness (and `solvable = true`). ``progress`` is called per query tried."""
    assert problem.source is not None
    path = problem.source
    text = path.read_text(encoding="utf-8").removeprefix("\ufeff")
    data = tomllib.loads(text)
    entries = list(data.get("queries", []))
    entries += [{"name": q.name, "start": q.start.tolist(), "goal": q.goal.tolist()}
                for q in problem.queries[len(entries):]]
    changed = data.pop("random_queries", None) is not None
    labeller: Labeller | None = None
    labelled, no_witness = 0, []
    for query, entry in zip(problem.queries, entries):
        if not needs_labels(query):
            continue
        if query.witness is not None:
            fields = {"solvable": True, "tier": str(query_tier(problem.scene, query.start, query.goal, query.witness,
                                                               problem.bounds.wrap,
                                                               problem.resolution_rad / STRICT_FACTOR))}
        else:
            labeller = labeller or Labeller(problem, reference)
            fields = labeller.label(query.start, query.goal).fields()
        if query.solvable and not fields["solvable"]:
            no_witness.append(query.name)
        else:
            entry.update({k: v for k, v in fields.items() if k not in entry})
            labelled += 1
        if progress is not None:
            progress()
    if labelled or changed:
        data["queries"] = entries
        write_problem(path, data, "".join(_leading_comments(text)))
    return FileLabels(path, labelled, tuple(no_witness))


def _leading_comments(text: str) -> list[str]:
    """The comment lines at the top of a TOML text (each with its newline)."""
    lines = text.splitlines(keepends=True)
    return list(itertools.takewhile(lambda line: line.startswith("#"), lines))

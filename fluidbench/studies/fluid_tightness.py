"""``python -m fluidbench.studies.fluid_tightness [problem files or dirs]``: how tight and how complete a scene's fluid models are.

Per scene: the number of obstacle models, the setup time of the models (CPU time, median of 3 warm builds, ms, and
per box),
and against FCL on N uniform random states in the joint bounds (seeded): how many states FCL finds in collision,
how many of those lie outside every obstacle model ("missed": must be 0 for correct models), and the fraction of
FCL-free states inside some model ("swallowed": free space the planner cannot use). Joint-limit planes are not
obstacle models and are left out. docs/profile.md reports the numbers; tests/planning/fluid/test_raycast.py asserts them.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numba as nb
import numpy as np

from fluidbench.planning.fluid import maps
from fluidbench.planning.fluid.obstacles import ModelNotApplicable, ObstacleModels, build_models
from fluidbench.world.problem import Problem, load_problems


@nb.njit(cache=True)
def inside_any(kinds: np.ndarray, rows: np.ndarray, dims: np.ndarray, table: np.ndarray, q: np.ndarray,
               keep: np.ndarray) -> np.ndarray:
    """Whether each row of q (count, 3) lies inside some model i with keep[i] (d_i < 0, cold inversions)."""
    out = np.zeros(q.shape[0], dtype=np.bool_)
    aux = np.zeros(maps.AUX)
    s = np.zeros(3)
    x = np.zeros(3)
    for k in range(q.shape[0]):
        for i in range(kinds.shape[0]):
            if not keep[i]:
                continue
            for j in range(3):
                x[j] = q[k, j] if j < dims[i] else 0.0
            for j in range(maps.AUX):
                aux[j] = 0.0
            if maps.model_state(kinds[i], rows[i], dims[i], x, s, aux, table) < 0.0:
                out[k] = True
                break
    return out


def scene_tightness(problem: Problem, samples: int = 10_000, seed: int = 0, margin_m: float = 0.005,
                    box_model: str = "ray", repeats: int = 3) -> dict[str, float]:
    """The numbers of the module doc for one problem (raises ModelNotApplicable if it has no models)."""
    build = lambda: build_models(problem, "exact", margin_m, 1.0, joint_limits=True, box_model=box_model)
    models: ObstacleModels = build()
    times = []
    for _ in range(repeats):
        began = time.process_time()  # CPU time: the machine is shared, wall time counts other processes
        models = build()
        times.append(time.process_time() - began)
    rng = np.random.default_rng(seed)
    q = rng.uniform(problem.bounds.lower, problem.bounds.upper, size=(samples, problem.arm.dof))
    padded = np.zeros((samples, 3))
    padded[:, : problem.arm.dof] = q
    valid = np.array([problem.scene.is_valid(x) for x in q])
    keep = models.kinds != maps.PLANE
    inside = inside_any(models.kinds, models.rows, models.dims, models.table, padded, keep)
    boxes = sum(o.TYPE == "box" for o in problem.obstacles)
    setup = statistics.median(times)
    return {"models": float(keep.sum()), "setup_ms": 1e3 * setup, "boxes": float(boxes),
            "invalid": float((~valid).sum()), "missed": float((~valid & ~inside).sum()),
            "swallowed_pct": 100.0 * float((valid & inside).sum()) / max(1, int(valid.sum()))}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m fluidbench.studies.fluid_tightness", description=__doc__.split("\n")[0])
    parser.add_argument("problems", nargs="+", type=Path, help="problem files or directories")
    parser.add_argument("--samples", type=int, default=10_000, help="uniform random states per scene")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--box-model", choices=("ray", "grid"), default="ray")
    args = parser.parse_args(argv)
    print(f"{'scene':24s} {'models':>6s} {'boxes':>5s} {'setup_ms':>9s} {'ms/box':>7s} {'invalid':>7s} {'missed':>6s} "
          f"{'swallowed %':>11s}")
    rows = []
    for problem in load_problems(args.problems):
        try:
            row = scene_tightness(problem, args.samples, args.seed, box_model=args.box_model)
        except ModelNotApplicable as error:
            print(f"{problem.name:24s} not applicable: {error}")
            continue
        rows.append(row)
        per_box = row["setup_ms"] / row["boxes"] if row["boxes"] else float("nan")
        print(f"{problem.name:24s} {row['models']:6.0f} {row['boxes']:5.0f} {row['setup_ms']:9.2f} {per_box:7.2f} "
              f"{row['invalid']:7.0f} {row['missed']:6.0f} {row['swallowed_pct']:11.3f}")
        sys.stdout.flush()
    if rows:
        per_box = [r["setup_ms"] / r["boxes"] for r in rows if r["boxes"]]
        print(f"{len(rows)} scenes: missed {sum(r['missed'] for r in rows):.0f} of {sum(r['invalid'] for r in rows):.0f} "
              f"FCL collisions; swallowed median {statistics.median(r['swallowed_pct'] for r in rows):.3f} %, max "
              f"{max(r['swallowed_pct'] for r in rows):.3f} %; setup median {statistics.median(r['setup_ms'] for r in rows):.2f} ms"
              + (f", per box median {statistics.median(per_box):.2f} ms, max {max(per_box):.2f} ms" if per_box else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

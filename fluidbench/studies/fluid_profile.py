"""``python -m fluidbench.studies.fluid_profile``: where a fluid preset's setup and solve spend their time (docs/profile.md).

For every query of the given problems: setup_s (the first setup in this process, which loads the numba kernels, and
the median of warm repeats), the median of warm solves, the kernel's counters (steps, field evaluations, model
inversions and flow terms per evaluation) and the solve split into its parts, measured by timing wrappers around the
planner's calls: the integration kernel itself (either integrator), the Python around it (source placement, array
set-up), the collision checks by the preset's checker (start/goal validity, the escape hops, the final hop and, with
``certify``, every streamline step), the escape and inside tests against the models, and the stall-recovery kicks.
"ns per model" divides the kernel's time by its model inversions.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections import defaultdict
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from fluidbench.planning.fluid import planner as planner_module
from fluidbench.planning.registry import PROJECT_ROOT as ROOT
from fluidbench.planning.registry import load_preset
from fluidbench.world.problem import Problem, load_problem

PARTS = ("kernel", "integrate_py", "checks", "escape", "inside", "kick")


@contextmanager
def _timed(obj: Any, name: str, part: str, totals: dict[str, float]) -> Iterator[None]:
    """Replace obj.name by a wrapper adding its wall time to totals[part] (restored on exit)."""
    original = getattr(obj, name)

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        began = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            totals[part] += time.perf_counter() - began

    setattr(obj, name, wrapper)
    try:
        yield
    finally:
        setattr(obj, name, original)


def _breakdown(planner: Any, solve: Callable[[], Any]) -> dict[str, float]:
    """Seconds per part of one solve (PARTS, plus "total"); "integrate_py" is _integrate minus its kernel call."""
    totals: dict[str, float] = defaultdict(float)
    with (_timed(planner_module, "integrate", "kernel", totals),
          _timed(planner_module, "integrate_bs23", "kernel", totals),
          _timed(planner, "_integrate", "integrate_all", totals),
          _timed(planner, "_valid", "checks", totals), _timed(planner, "_motion_valid", "checks", totals),
          _timed(planner, "_first_invalid_step", "checks", totals),
          _timed(planner, "_escape", "escape", totals), _timed(planner, "_inside", "inside", totals),
          _timed(planner, "_kick", "kick", totals)):
        began = time.perf_counter()
        solve()
        totals["total"] = time.perf_counter() - began
    totals["integrate_py"] = totals.pop("integrate_all", 0.0) - totals["kernel"]
    return dict(totals)


def profile_query(problem: Problem, preset: str, query: str, repeats: int, setup_repeats: int) -> dict[str, float]:
    """The numbers of one (problem, query): medians over warm setups and `repeats` warm solves (seconds)."""
    planner = load_preset(ROOT / "planners" / f"{preset}.toml").build()
    began = time.perf_counter()
    planner.setup(problem)
    first_setup = time.perf_counter() - began
    setups = []
    for _ in range(setup_repeats):
        began = time.perf_counter()
        planner.setup(problem)
        setups.append(time.perf_counter() - began)
    q = problem.query(query)
    result = planner.solve(q, 10.0, 1)  # warm
    solves = []
    for _ in range(repeats):
        began = time.perf_counter()
        planner.solve(q, 10.0, 1)
        solves.append(time.perf_counter() - began)
    parts = [_breakdown(planner, lambda: planner.solve(q, 10.0, 1)) for _ in range(repeats)]
    info = result.info
    evals = max(info.get("field_evals", 0.0), 1.0)
    kernel = statistics.median(p["kernel"] for p in parts)
    out = {
        "setup_first_s": first_setup, "setup_s": statistics.median(setups), "solve_s": statistics.median(solves),
        "solve_min_s": min(solves), "solved": float(result.solved), "models": info.get("models", 0.0),
        "steps": info.get("steps", 0.0), "evals": info.get("field_evals", 0.0),
        "states_per_eval": info.get("model_states", 0.0) / evals, "flows_per_eval": info.get("model_flows", 0.0) / evals,
        "ns_per_model": 1e9 * kernel / max(info.get("model_states", 0.0), 1.0),
    }
    for part in (*PARTS, "total"):
        out[part + "_s"] = statistics.median(p.get(part, 0.0) for p in parts)
    return out


ROW = ("{label:28s} {solved:3.0f} {models:4.0f} {steps:5.0f} {evals:5.0f} {states_per_eval:6.2f} {flows_per_eval:6.2f} "
       "{ns_per_model:6.0f} {setup_ms:8.3f} {solve_ms:8.3f} {kernel_ms:8.3f} {integrate_py_ms:7.3f} {checks_ms:7.3f} "
       "{escape_ms:7.3f} {inside_ms:7.3f} {kick_ms:7.3f}")
HEADER = ("query                        ok   m  steps evals st/ev  fl/ev  ns/mod setup_ms solve_ms kern_ms  py_ms  "
          "chk_ms  esc_ms  ins_ms kick_ms")


def _row(label: str, r: dict[str, float]) -> str:
    ms = {k[:-2] + "_ms": v * 1e3 for k, v in r.items() if k.endswith("_s")}
    return ROW.format(label=label[:28], **r, **ms)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m fluidbench.studies.fluid_profile", description=__doc__.splitlines()[0])
    parser.add_argument("problems", nargs="*", help="problem files (default problems/paper_walls.toml)")
    parser.add_argument("--preset", default="fluid", help="preset (default fluid)")
    parser.add_argument("--query", help="only this query (default: every query of each problem)")
    parser.add_argument("--repeats", type=int, default=30, help="warm solves measured (default 30)")
    parser.add_argument("--setup-repeats", type=int, default=5, help="warm setups measured (default 5)")
    args = parser.parse_args(argv)
    files = args.problems or [str(ROOT / "problems" / "paper_walls.toml")]
    print(f"preset {args.preset}; medians of {args.repeats} warm solves, {args.setup_repeats} warm setups; times in ms")
    print(HEADER)
    rows = []
    for file in files:
        problem = load_problem(file)
        for q in problem.queries:
            if args.query and q.name != args.query:
                continue
            r = profile_query(problem, args.preset, q.name, args.repeats, args.setup_repeats)
            rows.append(r)
            print(_row(f"{problem.name}/{q.name}", r), flush=True)
    if len(rows) > 1:
        keys = rows[0].keys()
        print(_row("median over queries", {k: statistics.median(r[k] for r in rows) for k in keys}))
        print(f"first setup in this process (numba load): {rows[0]['setup_first_s'] * 1e3:.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())

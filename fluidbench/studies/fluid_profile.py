"""``python -m fluidbench.studies.fluid_profile``: where a fluid preset's setup and solve spend their time (docs/profile.md).

For every query of the given problems: setup_s (the first setup in this process, which loads the numba kernels, and
the median of warm repeats), the median of warm solves, the kernel's counters (steps, field evaluations, model
inversions and flow terms per evaluation) and the solve split into disjoint parts by timing wrappers around the
planner's calls: ``kernel`` (the compiled streamline, :func:`fluidbench.planning.fluid.streamline.trace`: one call
per piece), ``checks`` (the checks made from Python by the preset's checker: start and goal validity, the hops out
of a model and the final hop; and, with the FCL checker, the certification), ``recovery`` (drawing a subgoal or a
kick) and ``other`` (the rest of ``solve``'s Python: arrays, the path, the result).

The kernel's own stages are replayed outside it on the solved query, each the median of ``repeats`` calls of the
same compiled code on the same inputs: ``ends`` (every model inverted cold at the start and the goal: the escape,
inside and placement inversions of the first piece), ``certify`` (the exact checker's certification of the solved
path at the preset's resolution, the states the kernel checks) and ``field`` = kernel - ends - certify (the
integration: field evaluations and the integrator). ``us_per_eval`` = field / field evaluations; ``ns_per_model`` =
field / model inversions. ``--tables`` reports the tabulated wall radii of the given scenes instead
(:func:`table_report`).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from collections import defaultdict
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack, contextmanager
from typing import Any

import numpy as np

from fluidbench.planning.fluid import maps, streamline
from fluidbench.planning.fluid.obstacles import TABLE_CELLS, build_models
from fluidbench.planning.fluid.superposition import invert_all
from fluidbench.planning.registry import PROJECT_ROOT as ROOT
from fluidbench.planning.registry import resolve_presets
from fluidbench.world.exact_checker import path_checks
from fluidbench.world.problem import Problem, load_problem

PARTS = ("kernel", "checks", "recovery", "other")
STAGES = ("ends", "certify", "field")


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
    """Seconds per part of one solve (PARTS, plus "total")."""
    totals: dict[str, float] = defaultdict(float)
    with ExitStack() as stack:
        stack.enter_context(_timed(streamline, "trace", "kernel", totals))
        for name in ("_valid", "_motion_valid", "_first_invalid_step"):
            stack.enter_context(_timed(planner, name, "checks", totals))
        for name in ("_subgoal", "_kick"):
            stack.enter_context(_timed(planner, name, "recovery", totals))
        began = time.perf_counter()
        solve()
        totals["total"] = time.perf_counter() - began
    totals["other"] = totals["total"] - sum(totals[p] for p in PARTS if p != "other")
    return dict(totals)


def _median_call(call: Callable[[], Any], repeats: int) -> float:
    """Median wall time of `repeats` calls, s."""
    times = []
    for _ in range(repeats):
        began = time.perf_counter()
        call()
        times.append(time.perf_counter() - began)
    return statistics.median(times)


def _stages(planner: Any, problem: Problem, query: Any, path: np.ndarray, repeats: int) -> dict[str, float]:
    """The replayed kernel stages "ends" and "certify" (module doc), s."""
    models = planner.models
    m = len(models)
    dists, grads, svals, aux = np.zeros(m), np.zeros((m, 3)), np.zeros((m, 3)), np.zeros(maps.AUX)
    start, goal = np.asarray(query.start, float), np.asarray(query.goal, float)

    def ends() -> None:
        for q in (start, goal):
            invert_all(models.kinds, models.rows, models.dims, models.table, q, dists, grads, svals, aux)

    out = {"ends": _median_call(ends, repeats), "certify": 0.0}
    if planner.options.certify and planner._exact is not None and path is not None and len(path) > 1:
        world, res = planner._exact.world, planner.resolution_rad
        trimmed = np.ascontiguousarray(path[:-1] if len(path) > 2 else path)  # the final hop is checked in Python
        out["certify"] = _median_call(lambda: path_checks(trimmed, res, world), repeats)
    return out


def profile_query(problem: Problem, preset: str, query: str, repeats: int, setup_repeats: int) -> dict[str, float]:
    """The numbers of one (problem, query): medians over warm setups and `repeats` warm solves (seconds)."""
    (chosen,) = resolve_presets([preset])
    planner = chosen.build()
    began, cpu = time.perf_counter(), time.process_time()
    planner.setup(problem)
    first_setup, first_cpu = time.perf_counter() - began, time.process_time() - cpu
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
    out = {
        "setup_first_s": first_setup, "setup_first_cpu_s": first_cpu, "setup_s": statistics.median(setups), "solve_s": statistics.median(solves),
        "solve_min_s": min(solves), "solved": float(result.solved), "models": info.get("models", 0.0),
        "steps": info.get("steps", 0.0), "evals": info.get("field_evals", 0.0),
        "states_per_eval": info.get("model_states", 0.0) / evals, "flows_per_eval": info.get("model_flows", 0.0) / evals,
    }
    for part in (*PARTS, "total"):
        out[part + "_s"] = statistics.median(p.get(part, 0.0) for p in parts)
    if planner.models is not None:
        stages = _stages(planner, problem, q, result.path, repeats)
        out["ends_s"], out["certify_s"] = stages["ends"], stages["certify"]
        out["field_s"] = max(out["kernel_s"] - stages["ends"] - stages["certify"], 0.0)
    else:
        out["ends_s"] = out["certify_s"] = out["field_s"] = 0.0
    out["us_per_eval"] = 1e6 * out["field_s"] / evals
    out["ns_per_model"] = 1e9 * out["field_s"] / max(info.get("model_states", 0.0), 1.0)
    return out


ROW = ("{label:28s} {solved:3.0f} {models:4.0f} {steps:5.0f} {evals:5.0f} {states_per_eval:6.2f} {flows_per_eval:6.2f} "
       "{us_per_eval:6.2f} {ns_per_model:6.0f} {setup_ms:8.3f} {solve_ms:8.3f} {kernel_ms:8.3f} {ends_ms:7.3f} "
       "{field_ms:7.3f} {certify_ms:7.3f} {checks_ms:7.3f} {recovery_ms:7.3f} {other_ms:7.3f}")
HEADER = ("query                        ok   m  steps evals st/ev  fl/ev  us/ev ns/mod setup_ms solve_ms  kern_ms  "
          "ends_ms field_ms cert_ms  chk_ms  rec_ms  oth_ms")


def _row(label: str, r: dict[str, float]) -> str:
    ms = {k[:-2] + "_ms": v * 1e3 for k, v in r.items() if k.endswith("_s")}
    return ROW.format(label=label[:28], **r, **ms)


def table_report(problem: Problem, repeats: int) -> dict[str, Any]:
    """The tabulated wall radii of one scene (fluid.tables): per exact wall joint set its dim, table cells and proved
    inflation K (rad; cells 0: no table, the Newton solve), and the warm set-up time of the fluid preset with the
    tables and with the Newton solve (min of `repeats`, s)."""
    models = build_models(problem, "exact", wall_rho="table")
    sets = []
    for i in np.flatnonzero((models.kinds == maps.WALL_TABLE) | (models.kinds == maps.RADIAL_WALL)):
        row = models.rows[i]
        key = (int(models.dims[i]), float(row[maps.ROW_K]),
               int(row[maps.ROW_TABLE]) if models.kinds[i] == maps.WALL_TABLE else -1)
        if key in {s[:3] for s in sets}:
            continue  # another image of a set already listed
        first = key[2]
        cells = int(models.table[first, 0]) if first >= 0 else 0
        inflation = 0.0
        if first >= 0:
            values = models.table[first + 1 :].ravel()[: 2 * key[0] * (cells + 1) ** (key[0] - 1)]
            inflation = float(values[1::2].max())
        sets.append((*key, cells, inflation))
    (chosen,) = resolve_presets(["fluid"])
    setup = {}
    for wall_rho in ("table", "newton"):
        planner = chosen.build()
        planner.options = dataclasses.replace(planner.options, wall_rho=wall_rho)
        times = []
        for _ in range(repeats + 1):
            began = time.perf_counter()
            planner.setup(problem)
            times.append(time.perf_counter() - began)
        setup[wall_rho] = min(times[1:])
    ray = bool(np.any(models.kinds == maps.RAY_LINK))
    return {"sets": [(dim, cells, inflation) for dim, _, _, cells, inflation in sets], "setup_table_s": setup["table"],
            "setup_newton_s": setup["newton"], "ray_cast": ray}


def _tables_main(files: Sequence[str], repeats: int) -> None:
    """Print table_report per scene and a summary (the --tables mode)."""
    print(f"tabulated wall radii; set-up: min of {repeats} warm set-ups, ms")
    print("scene                     sets  (dim, cells, K rad) ...                     table_ms newton_ms")
    reports = []
    for file in files:
        problem = load_problem(file)
        r = table_report(problem, repeats)
        reports.append(r)
        shown = " ".join(f"({d},{c},{k:.1e})" for d, c, k in r["sets"])
        print(f"{problem.name[:25]:25s} {len(r['sets']):4d}  {shown[:44]:44s} {r['setup_table_s'] * 1e3:8.3f} "
              f"{r['setup_newton_s'] * 1e3:9.3f}" + ("  (ray-cast models too)" if r["ray_cast"] else ""))
    three = [s for r in reports for s in r["sets"] if s[0] == 3]
    radial = [r for r in reports if not r["ray_cast"]]
    if three:
        ks = np.array([k for _, c, k in three if c > 0])
        print(f"3-D sets: {len(three)}; first cell count {TABLE_CELLS[3][0]}: "
              f"{sum(1 for _, c, _ in three if c == TABLE_CELLS[3][0])}, finer: "
              f"{sum(1 for _, c, _ in three if c > TABLE_CELLS[3][0])}, Newton solve: "
              f"{sum(1 for _, c, _ in three if c == 0)}; K median {np.median(ks):.1e} rad, max {ks.max():.1e}")
    if radial:
        table = np.array([r["setup_table_s"] for r in radial]) * 1e3
        newton = np.array([r["setup_newton_s"] for r in radial]) * 1e3
        print(f"scenes without ray-cast models: {len(radial)}; set-up median {np.median(table):.3f} ms with tables "
              f"({int((table > 1.0).sum())} above 1 ms), {np.median(newton):.3f} ms with the Newton solve")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m fluidbench.studies.fluid_profile", description=__doc__.splitlines()[0])
    parser.add_argument("problems", nargs="*", help="problem files (default problems/paper_walls.toml)")
    parser.add_argument("--preset", default="fluid", help="preset, NAME@RES too (default fluid)")
    parser.add_argument("--query", help="only this query (default: every query of each problem)")
    parser.add_argument("--repeats", type=int, default=30, help="warm solves measured (default 30)")
    parser.add_argument("--setup-repeats", type=int, default=5, help="warm setups measured (default 5)")
    parser.add_argument("--tables", action="store_true",
                        help="instead: per scene, the tabulated wall radii (cells, proved inflation) and the set-up "
                             "time with tables and with the Newton solve")
    args = parser.parse_args(argv)
    files = args.problems or [str(ROOT / "problems" / "paper_walls.toml")]
    if args.tables:
        _tables_main(files, args.setup_repeats)
        return 0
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
        print(f"first setup in this process (numba's cache load, or the kernels' compile with an empty "
              f"NUMBA_CACHE_DIR): {rows[0]['setup_first_s'] * 1e3:.1f} ms, {rows[0]['setup_first_cpu_s']:.2f} s CPU")
    return 0


if __name__ == "__main__":
    sys.exit(main())

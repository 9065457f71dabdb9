"""The fluid planner as a real ompl.base.Planner: inside og.SimpleSetup and ompl.tools.Benchmark next to og.RRTstar,
with the .log converted by OMPL's own ompl_benchmark_statistics."""

import sqlite3
import subprocess
import sys

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import tools as ot

from fluidbench.planning.ompl.planners import FluidOmplPlanner
from fluidbench.planning.ompl.space import array_to_state, from_path_geometric, make_space_information


def _setup(problem, query="paper"):
    si = make_space_information(problem)
    ss = og.SimpleSetup(si)
    q = problem.query(query)
    start, goal = si.allocState(), si.allocState()
    array_to_state(si, q.start, start)
    array_to_state(si, q.goal, goal)
    ss.setStartAndGoalStates(start, goal)
    return si, ss


def test_fluid_solves_inside_simple_setup(walls):
    si, ss = _setup(walls)
    planner = FluidOmplPlanner(si, walls)
    ss.setPlanner(planner)
    status = ss.solve(5.0)
    assert status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    path = from_path_geometric(ss.getSolutionPath(), si)
    np.testing.assert_allclose(path[0], walls.query("paper").start)
    np.testing.assert_allclose(path[-1], walls.query("paper").goal)
    assert walls.scene.path_valid(path, walls.resolution_rad / 10)
    # the same path as the fluid planner's own contract returns
    np.testing.assert_allclose(path, planner.last_result.path)


def test_fluid_runs_in_ompl_benchmark_next_to_rrtstar(walls, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # ompl.tools.Benchmark writes its console log into the working directory
    si, ss = _setup(walls)
    bench = ot.Benchmark(ss, "paper_walls")
    bench.addPlanner(og.RRTstar(si))
    bench.addPlanner(FluidOmplPlanner(si, walls))
    request = ot.Request(0.2, 1024.0, 2)
    request.displayProgress = False
    bench.benchmark(request)
    log = tmp_path / "bench.log"
    bench.saveResultsToFile(str(log))
    db = tmp_path / "bench.db"
    subprocess.run([sys.executable, "-m", "ompl.ompl_benchmark_statistics", str(log), "-d", str(db)], check=True,
                   capture_output=True)
    with sqlite3.connect(db) as conn:
        planners = {name: pid for pid, name in conn.execute("SELECT id, name FROM plannerConfigs")}
        assert set(planners) == {"geometric_RRTstar", "geometric_FluidPlanner"}
        solved = dict(conn.execute("SELECT plannerid, SUM(solved) FROM runs GROUP BY plannerid"))
        lengths = dict(conn.execute("SELECT plannerid, AVG(solution_length) FROM runs GROUP BY plannerid"))
    fluid = planners["geometric_FluidPlanner"]
    assert solved[fluid] == 2
    assert 5.5 < lengths[fluid] < 9.0

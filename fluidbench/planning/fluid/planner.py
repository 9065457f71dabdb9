"""FluidPlanner: the paper's S-space fluid planner behind the fluidbench Planner contract.

setup(problem) builds the S-space obstacle models (fluid.obstacles) and warms the numba kernels (timed as setup_s);
solve(query) places a sink at the goal and a source behind the start in every model's S-space (docs/design.md), integrates
the blended field (fluid.superposition, fluid.integrate) without calling FCL, optionally recovers from a stall with a
tangential kick or the flow to a random subgoal, and ends with a collision-checked straight hop to the goal. Its own
collision checks (the start/goal validity checks, the hops, and with ``certify`` every step of the streamline at the
problem's resolution) go through the preset's checker: FCL (the Scene) or the compiled exact checker; the harness
re-checks the whole path.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fluidbench.planning.contract import PlanResult, Status
from fluidbench.planning.fluid import streamline
from fluidbench.planning.fluid import settings as S
from fluidbench.planning.fluid.integrate import MESSAGES, SPEED_FLOOR, Termination
from fluidbench.planning.fluid.maps import AUX
from fluidbench.planning.fluid.nd_planner import NdFluidPlanner
from fluidbench.planning.fluid.obstacles import (
    MODEL_KINDS,
    WALL_RHO,
    ModelNotApplicable,
    ObstacleModels,
    build_models,
    clear_model_cache,
)
from fluidbench.planning.fluid.superposition import (
    Models,
    Placement,
    field_from_python,
    model_distances,
    place_sources,
)
from fluidbench.world.exact_checker import ExactChecker
from fluidbench.world.problem import Problem, Query
from fluidbench.world.scene import Obstacle

INTEGRATORS = ("midpoint", "bs23")
OMPL_DEFAULT = "ompl"  # resolution_rad: OMPL's default longest valid segment (fluidbench.planning.ompl.space)
CHECKERS = ("fcl", "exact")
RECOVERIES = ("kick", "subgoal")
RECOVERABLE = (Termination.STALLED, Termination.STAGNATION, Termination.ENTERED_MODEL, Termination.CROSSED_OBSTACLE)
# whether this process has run the kernels once (every call has the same argument types, so numba compiles or loads
# them once per process; a forked worker inherits the flag of a server that warmed them)
_kernels_loaded = False
_NO_WORLD = np.zeros(0)  # the streamline kernel's world argument when it certifies nothing
_traced = [False]  # the same for the streamline kernel (per arm dof it is one specialisation: arrays of any shape)


@dataclass(frozen=True)
class FluidOptions:
    """Options of the fluid planner (angles in radians, lengths of the arm in metres).

    model: "exact" (radial maps onto the true wall sets) or "paper" (ellipsoid + elliptic column, eqs. 8-10).
    wall_rho: the exact wall sets' radius rho(u): "table" (tabulated at setup, one Newton step per evaluation and a
    proved error bound absorbed by inflation: fluid.tables) or "newton" (the root solved by Newton at every
    evaluation).
    integrator: "midpoint" (the RK2 scheme of integrate.integrate: h = clamp(step_gain * d_min, step_rad,
    max_step_rad)) or "bs23" (integrate.integrate_bs23: Bogacki-Shampine 3(2) steps in [step_rad, max_step_rad]
    with local error <= error_tol_rad and chord sag <= sag_fraction times the smaller clearance at the step's ends;
    step_gain unused).
    source_strength, sink_strength: Q_s, Q_d (eq. 2). source_offset_rad: Delta_d of eq. 1.
    moving_source: place the source Delta_d behind the current point instead of behind the start.
    symmetry_break_rad: deterministic offset of the integration start in theta_1 (docs/design.md: the paper's own query
    lies on the symmetry axis of its models and stalls at the front stagnation point without it).
    guard_band_rad: no-penetration guard band (0 = off). margin_m: clearance added to every wall model.
    shell_rad: width of the radial map's blending shell. recoveries: recoverable stops (a stall, a refused projection,
    a rejected step) the run recovers from before it gives up, each by `recovery`: "kick" (a tangential
    perturbation of recovery_rad at the stuck point, then on toward the goal) or "subgoal" (a random subgoal within
    subgoal_rad of the stuck point, outside every model: the flow to it, then on toward the goal; the random-subgoal
    escape of randomised potential-field planners, docs/design.md item 13).
    escape_rad: > 0 lets a valid start or goal that lies inside a (conservative) model leave it by a radial,
    collision-checked hop to escape_rad outside the surface (0 = report it as "model not applicable").
    joint_limits: model every joint-limit face as a plane (mirrored flow), so the flow stays inside the bounds.
    max_projections: a step that ends inside a model is projected back out along grad d, at most this many times
    in a row (0 = entering a model ends the run, as in the paper's scheme).
    checker: the planner's own collision checks: "fcl" (the problem's Scene) or "exact" (the compiled
    :class:`~fluidbench.world.exact_checker.ExactChecker`, FCL's verdicts; what RRTConnect gets in rrtconnect_exact).
    certify: check every step of the streamline (OMPL's discrete motion check at the motion resolution) and
    treat a rejected step as a recoverable stop (CROSSED_OBSTACLE: cut the path at the step, recover, go on), so a path
    through a sliver no model covers is never returned as a solution.
    resolution_rad: the motion resolution of every check along a motion (the certification and the hops), rad, or
    "ompl" (OMPL's default longest valid segment, 1 % of the space's maximum extent), as an OMPL preset's; None: the
    problem's resolution_rad. The resolution variant NAME@RES of a fluid preset sets it.
    """

    model: str = "exact"
    wall_rho: str = "table"
    integrator: str = "midpoint"
    error_tol_rad: float = 1e-3
    sag_fraction: float = 0.5
    step_rad: float = 0.02
    max_step_rad: float = 0.1
    step_gain: float = 0.5
    goal_tolerance_rad: float = 0.02
    source_strength: float = 1.0
    sink_strength: float = 1.0
    source_offset_rad: float = 0.1
    moving_source: bool = False
    symmetry_break_rad: float = 1e-3
    guard_band_rad: float = 0.02
    margin_m: float = 0.005
    shell_rad: float = 1.0
    max_path_rad: float = 60.0
    stall_window: int = 100
    recoveries: int = 3
    recovery: str = "kick"
    recovery_rad: float = 0.05
    subgoal_rad: float = 1.5
    escape_rad: float = 0.01
    joint_limits: bool = True
    max_projections: int = 10
    checker: str = "fcl"
    certify: bool = False
    resolution_rad: float | str | None = None

    def __post_init__(self) -> None:
        res = self.resolution_rad
        if not (res is None or res == OMPL_DEFAULT or (isinstance(res, (int, float)) and not isinstance(res, bool)
                                                       and math.isfinite(res) and res > 0)):
            raise ValueError(f"resolution_rad: must be a finite number > 0 (rad), {OMPL_DEFAULT!r} or unset, "
                             f"not {res!r}")
        if self.checker not in CHECKERS:
            raise ValueError(f"checker: must be one of {list(CHECKERS)}, not {self.checker!r}")
        if self.model not in MODEL_KINDS:
            raise ValueError(f"model: must be one of {list(MODEL_KINDS)}, not {self.model!r}")
        if self.recovery not in RECOVERIES:
            raise ValueError(f"recovery: must be one of {list(RECOVERIES)}, not {self.recovery!r}")
        if self.wall_rho not in WALL_RHO:
            raise ValueError(f"wall_rho: must be one of {list(WALL_RHO)}, not {self.wall_rho!r}")
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator: must be one of {list(INTEGRATORS)}, not {self.integrator!r}")
        for name in ("step_rad", "max_step_rad", "step_gain", "goal_tolerance_rad", "source_strength", "sink_strength", "source_offset_rad",
                     "shell_rad", "max_path_rad", "error_tol_rad", "subgoal_rad", "sag_fraction"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: must be a finite number > 0, not {value!r}")
        for name in ("symmetry_break_rad", "guard_band_rad", "margin_m", "recovery_rad", "escape_rad"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name}: must be a finite number >= 0, not {value!r}")
        for name in ("stall_window", "recoveries", "max_projections"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise ValueError(f"{name}: must be an integer >= 0, not {value!r}")
        for name in ("moving_source", "joint_limits", "certify"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name}: must be true or false, not {getattr(self, name)!r}")


def _settings(opts: FluidOptions, problem: Problem, resolution_rad: float) -> np.ndarray:
    """The streamline kernels' settings array (fluidbench.planning.fluid.settings, its slots)."""
    out = np.zeros(S.SIZE)
    out[S.OFFSET] = opts.source_offset_rad
    out[S.Q_SOURCE] = opts.source_strength
    out[S.Q_SINK] = opts.sink_strength
    out[S.MOVING] = opts.source_offset_rad if opts.moving_source else 0.0
    out[S.BAND] = opts.guard_band_rad
    out[S.STEP] = opts.step_rad
    out[S.MAX_STEP] = max(opts.max_step_rad, opts.step_rad)
    out[S.GAIN] = opts.step_gain
    out[S.ERROR_TOL] = opts.error_tol_rad
    out[S.SAG] = opts.sag_fraction
    out[S.TOL] = opts.goal_tolerance_rad
    out[S.MAX_LENGTH] = opts.max_path_rad
    out[S.WINDOW] = opts.stall_window
    out[S.MAX_PROJECTIONS] = opts.max_projections
    out[S.BS23] = 1.0 if opts.integrator == "bs23" else 0.0
    out[S.ESCAPE] = opts.escape_rad
    out[S.RESOLUTION] = resolution_rad
    dof = problem.arm.dof
    out[S.LOWER : S.LOWER + dof] = problem.bounds.lower
    out[S.UPPER : S.UPPER + dof] = problem.bounds.upper
    return out


def _padded(q: np.ndarray) -> np.ndarray:
    """q as a fresh writable 3-vector (zeros past the arm's joints), the kernels' layout."""
    out = np.zeros(3)
    out[: len(q)] = q
    return out


class FluidPlanner:
    """The fluid S-space planner (ACRA 2012) with the fixes measured in docs/design.md."""

    algorithm = "fluidbench.planning.fluid:FluidPlanner"

    def __init__(self, options: FluidOptions = FluidOptions(), name: str = "fluid") -> None:
        self.options = options
        self.name = name
        self.problem: Problem | None = None
        self.models: ObstacleModels | None = None
        self.not_applicable = ""
        self._exact: ExactChecker | None = None
        self.resolution_rad: float | None = None  # the motion resolution in use (rad), known after setup
        # how options.resolution_rad becomes rad on a problem: the registry gives OMPL's own rule,
        # fluidbench.planning.ompl.space.motion_resolution (this package cannot import it: that package imports this)
        self.resolution_rule: Callable[[Problem, float | str], float] | None = None
        self._inputs_key: tuple[Any, ...] | None = None
        # (models, their kernel view, the same as a plain tuple for streamline.trace): rebuilt when models is replaced
        self._kernel_models: tuple[ObstacleModels | None, Models | None, tuple[np.ndarray, ...]] = (None, None, ())
        self._nd: NdFluidPlanner | None = None  # arms of more than 3 links: the n-link planner

    @classmethod
    def from_params(cls, name: str, params: dict[str, Any]) -> FluidPlanner:
        """Build from a preset's [params] table; unknown keys raise ValueError naming them."""
        known = {f.name for f in dataclasses.fields(FluidOptions)}
        unknown = sorted(set(params) - known)
        if unknown:
            raise ValueError(f"unknown param {unknown[0]!r} (known: {', '.join(sorted(known))})")
        return cls(FluidOptions(**params), name=name)

    def params(self) -> dict[str, Any]:
        """The options as a plain dict (for the `params` column)."""
        return dataclasses.asdict(self.options)

    def setup(self, problem: Problem) -> None:
        """Build the S-space models of the problem's obstacles and compile/warm the kernels."""
        self.problem = problem
        opts = self.options
        self.resolution_rad = float(problem.resolution_rad)
        if opts.resolution_rad is not None:
            if self.resolution_rule is not None:
                self.resolution_rad = float(self.resolution_rule(problem, opts.resolution_rad))
            elif opts.resolution_rad == OMPL_DEFAULT:
                raise ValueError(f"resolution_rad {OMPL_DEFAULT!r} needs OMPL's rule (resolution_rule): build the "
                                 f"planner through the registry (NAME@{OMPL_DEFAULT})")
            else:
                self.resolution_rad = float(opts.resolution_rad)
        self._nd = None
        if problem.arm.dof > 3:  # flows in 2-D and 3-D above; more links: the n-D flow of nd_planner
            if opts.model == "paper":
                self.models, self.not_applicable = None, (f"the paper's models are 2-D and 3-D; this arm has "
                                                          f"{problem.arm.dof} links")
                return
            self._nd = NdFluidPlanner(self.resolution_rad, self.name)
            self._nd.setup(problem)
            return
        self._exact = ExactChecker(problem) if opts.checker == "exact" else None
        dof = problem.arm.dof
        self._ends = np.zeros((streamline.ENDS, dof))
        self._stats = np.zeros(streamline.STATS, dtype=np.int64)
        self._kernel_inputs()
        clear_model_cache()
        try:
            self.models = build_models(problem, opts.model, opts.margin_m, opts.shell_rad, opts.joint_limits,
                                       wall_rho=opts.wall_rho)
            self.not_applicable = ""
        except ModelNotApplicable as error:
            self.models, self.not_applicable = None, str(error)
            return
        global _kernels_loaded
        if not _kernels_loaded:  # numba compile/cache load of solve's kernels happens here, not in solve; once
            q = np.zeros(dof)  # per process
            self._inside(q)  # model_distances (the recoveries' inside tests)
            self.direction(q, q + 1e-3)  # the field kernel called directly (the reactive episodes' step)
            if self._exact is not None:
                self._exact.first_invalid_segment(np.zeros((2, dof)), self.resolution_rad)  # the FCL-free hops
            _kernels_loaded = True
        if not _traced[0]:  # the streamline kernel: one specialisation, loaded on a two-step piece
            self._trace(np.zeros(dof), np.full(dof, 1e-3), 2, prepare=False, prev=np.zeros(dof), has_prev=False,
                        cut_from=0, world=self._exact.world if self._exact is not None else _NO_WORLD)
            _traced[0] = True

    def _kernel_inputs(self) -> tuple[np.ndarray, np.ndarray]:
        """(settings, world) of the streamline kernel for the current options, problem and checker (rebuilt when one
        of them was replaced since the last call): world is the exact checker's packed world when it certifies the
        streamline itself, else empty (the FCL checker certifies in Python, :meth:`_piece`)."""
        key = (self.options, self.problem, self._exact)
        if self._inputs_key is None or any(a is not b for a, b in zip(key, self._inputs_key)):
            assert self.problem is not None and self.resolution_rad is not None
            opts = self.options
            world = self._exact.world if self._exact is not None and opts.certify else _NO_WORLD
            self._inputs = (_settings(opts, self.problem, self.resolution_rad), world)
            self._path = np.zeros((int(math.ceil(opts.max_path_rad / opts.step_rad)) + 2, self.problem.arm.dof))
            self._inputs_key = key
        return self._inputs

    def _models(self) -> Models:
        """The current models as the kernels take them (built once per models object: setup, set_obstacles)."""
        assert self.models is not None
        if self._kernel_models[0] is not self.models:
            models = self.models
            kernel = Models(models.kinds, models.rows, models.dims, models.table)
            self._kernel_models = (models, kernel, tuple(kernel))
        kernel = self._kernel_models[1]
        assert kernel is not None
        return kernel

    def _placement(self, q0: np.ndarray, goal: np.ndarray) -> Placement:
        """A sink at the goal and a source source_offset_rad behind q0 in every model's S-space (docs/design.md,
        "The fluid planner"), with the options' strengths and a fixed source."""
        assert self.models is not None
        opts, models = self.options, self.models
        m = len(models)
        placement = Placement(np.zeros((m, 3)), np.zeros(m, dtype=np.bool_), np.zeros((m, 3)),
                              np.zeros(m, dtype=np.bool_), float(opts.source_strength), float(opts.sink_strength), 0.0)
        place_sources(models.kinds, models.rows, models.dims, models.table, _padded(q0), _padded(goal),
                      opts.source_offset_rad, placement.sources, placement.sinks, placement.source_images,
                      placement.sink_images)
        return placement

    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> float:
        """Rebuild the S-space models for new obstacle poses (a moving scene's snapshot); returns the time taken, s.

        The problem's arm and bounds stay; a pose no model can represent leaves ``models`` None and the reason in
        ``not_applicable`` (as :meth:`setup` does). Walls are closed-form, boxes ray-cast from their pose. Only the
        models move (the reactive episodes use :meth:`direction` and :meth:`distances`): :meth:`solve`'s own
        collision checks stay on the problem's obstacles.
        """
        if self.problem is None:
            raise RuntimeError("setup(problem) must be called before set_obstacles")
        began = time.perf_counter()
        opts = self.options
        moved = dataclasses.replace(self.problem, obstacles=tuple(obstacles))
        try:
            self.models = build_models(moved, opts.model, opts.margin_m, opts.shell_rad, opts.joint_limits,
                                       wall_rho=opts.wall_rho)
            self.not_applicable = ""
        except ModelNotApplicable as error:
            self.models, self.not_applicable = None, str(error)
        return time.perf_counter() - began

    def direction(self, q: np.ndarray, goal: np.ndarray, origin: np.ndarray | None = None) -> tuple[np.ndarray, float]:
        """The field's unit direction at q for a flow from origin towards goal (rad), and the smallest model
        distance d_min (rad; < 0: q is inside a model).

        The source sits source_offset_rad behind ``origin`` (default: q itself) and the sink at the goal, in every
        model's S-space, as :meth:`solve` places them for its start; the velocity is the same kernel
        (:func:`fluidbench.planning.fluid.superposition.field`) the integrator steps along. Following it from origin traces
        the streamline :meth:`solve` integrates. A vanishing or non-finite velocity (a stagnation point) gives a
        zero vector.
        """
        if self.models is None:
            raise ModelNotApplicable(self.not_applicable or "setup(problem) must be called before direction")
        q = np.array(q, dtype=float)
        goal = np.array(goal, dtype=float)
        placement = self._placement(q if origin is None else np.asarray(origin, dtype=float), goal)
        m = len(self.models)
        out, dists = np.zeros(len(q)), np.zeros(m)
        # plain tuples, allocated here: numba's dispatcher types them faster than named ones (field_from_python), and
        # a struct returned by a kernel (field_work) costs a boxing per array
        work = (dists, np.zeros(m), np.zeros((m, 3)), np.zeros((m, AUX)), np.zeros(m), np.zeros(m, dtype=np.bool_),
                np.zeros((5, 3)))
        self._models()
        field_from_python(q, goal, self._kernel_models[2], tuple(placement), float(self.options.guard_band_rad), out,
                          work)
        speed = float(np.linalg.norm(out))
        unit = out / speed if math.isfinite(speed) and speed > SPEED_FLOOR else np.zeros(len(q))
        return unit, float(dists.min())

    def distances(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every current model's distance d_i(q) (rad; < 0 inside) and grad_q d_i (rows of an (m, 3) array, zero past
        the model's dims): the kernel :meth:`solve` uses for its inside tests (the reactive episodes' safety filter)."""
        if self.models is None:
            raise ModelNotApplicable(self.not_applicable or "setup(problem) must be called before distances")
        models = self.models
        dists, grads = np.zeros(len(models)), np.zeros((len(models), 3))
        model_distances(models.kinds, models.rows, models.dims, models.table, _padded(np.asarray(q, dtype=float)),
                        dists, grads)
        return dists, grads

    def _trace(self, q0: np.ndarray, target: np.ndarray, max_steps: int, prepare: bool, prev: np.ndarray,
               has_prev: bool, cut_from: int, world: np.ndarray | None = None) -> np.ndarray:
        """One compiled call of :func:`fluidbench.planning.fluid.streamline.trace` from q0 towards target (rad);
        returns the stats array (streamline.STATS slots); the piece is in self._path, the escaped ends in
        self._ends. world: the exact world to certify with (default: the preset's, empty without certify)."""
        ends = self._ends
        settings, certify_with = self._kernel_inputs()
        ends[streamline.Q0] = q0
        ends[streamline.TARGET] = target
        ends[streamline.PREV] = prev
        self._models()  # the plain tuple: numba's dispatcher types it faster than the named one (streamline.trace)
        streamline.trace(self._kernel_models[2], settings, ends, certify_with if world is None else world, prepare,
                         has_prev, cut_from, max_steps, self._path, self._stats)
        return self._stats

    def _integrate(self, q0: np.ndarray, goal: np.ndarray,
                   max_steps: int) -> tuple[np.ndarray, Termination, tuple[int, int, int]]:
        """The streamline from q0 towards goal (rad), uncertified: the waypoints, why it stopped, and its cost
        counters (field evaluations, model inversions, model flow terms)."""
        stats = self._trace(np.asarray(q0, float), np.asarray(goal, float), max_steps, prepare=False, prev=q0,
                            has_prev=False, cut_from=0, world=_NO_WORLD)
        count = stats[streamline.RAW]
        return (self._path[1 : 1 + count].copy(), Termination(stats[streamline.CODE]),
                (int(stats[streamline.EVALS]), int(stats[streamline.STATES]), int(stats[streamline.FLOWS])))

    def _inside(self, q: np.ndarray) -> str:
        """Name of the first model whose interior contains q, or ''."""
        models = self.models
        assert models is not None
        dists, grads = np.zeros(len(models)), np.zeros((len(models), 3))
        model_distances(models.kinds, models.rows, models.dims, models.table, _padded(q), dists, grads)
        inside = np.flatnonzero(dists < 0.0)
        return models.names[inside[0]] if len(inside) else ""

    def _valid(self, q: np.ndarray) -> bool:
        """Whether q (rad, an array of the arm's dof) is collision-free by the preset's checker (one check)."""
        assert self.problem is not None
        if self._exact is None:
            return self.problem.scene.is_valid(q)
        self.problem.scene.checks += 1  # ExactChecker.is_valid without its input conversion (q is ours): 1 us less
        return self._exact.free(tuple(q.tolist()), self._exact.world)

    def _motion_valid(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Whether the segment a -> b (rad; both ends included) is collision-free by the preset's checker at the
        motion resolution (resolution_rad)."""
        assert self.problem is not None and self.resolution_rad is not None
        if self._exact is None:
            return self.problem.scene.motion_valid(a, b, self.resolution_rad)
        if not self._valid(a):
            return False
        k = self._exact.segment(tuple(a.tolist()), tuple(b.tolist()), self.resolution_rad, 1, self._exact.world)
        self.problem.scene.checks += abs(k)  # as ExactChecker.motion_valid counts
        return k > 0

    def _first_invalid_step(self, polyline: np.ndarray) -> int:
        """Index i of the first segment polyline[i] -> polyline[i + 1] (polyline[0] valid) the preset's checker
        rejects at the motion resolution (resolution_rad), or -1."""
        assert self.problem is not None and self.resolution_rad is not None
        if self._exact is not None:
            return self._exact.first_invalid_segment(polyline, self.resolution_rad)
        scene, res = self.problem.scene, self.resolution_rad
        return next((i for i in range(len(polyline) - 1) if not scene.motion_valid(polyline[i], polyline[i + 1], res)),
                    -1)

    def _piece(self, q0: np.ndarray, target: np.ndarray, max_steps: int, pieces: list[np.ndarray],
               prepare: bool) -> tuple[np.ndarray, Termination, np.ndarray]:
        """The next piece of the path from q0 towards target (one kernel call), certified from the last certified
        point (the previous piece's end, or the start): its kept waypoints, why it stopped (CROSSED_OBSTACLE for a
        rejected step) and the stats. prepare: the first piece (pieces = [start]), escape and inside tests first."""
        has_prev = bool(pieces) and len(pieces[-1]) > 0
        prev = pieces[-1][-1] if has_prev else q0
        stats = self._trace(q0, target, max_steps, prepare, prev, has_prev, 1 if pieces else 0)
        if stats[streamline.CODE] == streamline.NOT_INTEGRATED:
            return self._path[:0], Termination.REACHED, stats
        if self._exact is not None:
            self.problem.scene.checks += int(stats[streamline.CHECKS])
        first, count = int(stats[streamline.KEEP_FROM]), int(stats[streamline.COUNT])
        piece, why = self._path[first : first + count].copy(), Termination(stats[streamline.CODE])
        if self.options.certify and self._exact is None:  # the FCL checker: certified here, step by step
            if prepare:  # the path so far: the start, unless the escaped q0 is the start itself
                pieces = pieces if np.any(self._ends[streamline.Q0] != pieces[-1][-1]) else []
            polyline = np.vstack([pieces[-1][-1:], piece]) if pieces else piece
            bad = self._first_invalid_step(polyline)
            if bad >= 0:  # keep the waypoints before the rejected step
                piece = polyline[1 : bad + 1] if pieces else polyline[: bad + 1]
                why = Termination.CROSSED_OBSTACLE
                stats[streamline.REJECTED] = 1
        return piece, why, stats

    def solve(self, query: Query, budget_s: float, seed: int) -> PlanResult:
        """Integrate the fluid field from query.start to query.goal within budget_s seconds."""
        if self.problem is None:
            raise RuntimeError("setup(problem) must be called before solve")
        if self._nd is not None:
            return self._nd.solve(query, budget_s, seed)
        began = time.perf_counter()
        opts = self.options
        start, goal = np.asarray(query.start, float), np.asarray(query.goal, float)
        if not self._valid(start):
            return PlanResult(Status.INVALID_START, message="start is in collision")
        if not self._valid(goal):
            return PlanResult(Status.INVALID_GOAL, message="goal is in collision")
        if self.models is None:
            return PlanResult(Status.INFEASIBLE, message=f"model not applicable: {self.not_applicable}")
        q0 = start.copy()
        inward = 1.0 if start[0] + opts.symmetry_break_rad <= self.problem.bounds.upper[0] else -1.0
        q0[0] += inward * opts.symmetry_break_rad
        max_steps = int(math.ceil(opts.max_path_rad / opts.step_rad))
        # the first piece: the start and goal escaped out of any model holding them, then the flow (one call)
        piece, why, stats = self._piece(q0, goal, max_steps, [start[None, :]], prepare=True)
        q0, approach = self._ends[streamline.Q0].copy(), self._ends[streamline.TARGET].copy()
        if opts.escape_rad > 0 and not (self._motion_valid(start, q0) and self._motion_valid(approach, goal)):
            return PlanResult(Status.INFEASIBLE, message="model not applicable: no valid hop out of a model")
        for label, slot in (("start", streamline.INSIDE_Q0), ("goal", streamline.INSIDE_TARGET)):
            if stats[slot] >= 0:
                return PlanResult(Status.INFEASIBLE,
                                  message=f"model not applicable: {label} inside {self.models.names[stats[slot]]}")
        rng = None  # made at the first recovery (numpy's default_rng costs ~50 us, a fifth of a solve)
        pieces = [start[None, :]] if (q0 != start).any() else []
        steps = evals = states = flows = recoveries = rejected = 0
        target = approach  # or, after a "subgoal" recovery, the subgoal until the flow to it stops
        while True:
            steps += int(stats[streamline.RAW])
            evals += int(stats[streamline.EVALS])
            states += int(stats[streamline.STATES])
            flows += int(stats[streamline.FLOWS])
            rejected += int(stats[streamline.REJECTED])
            pieces.append(piece)
            at_subgoal = target is not approach and why == Termination.REACHED
            target = approach
            if at_subgoal:  # on toward the goal from the subgoal
                q0 = piece[-1]
                piece, why, stats = self._piece(q0, target, max_steps - steps, pieces, prepare=False)
                continue
            if why not in RECOVERABLE or recoveries >= opts.recoveries or time.perf_counter() - began > budget_s:
                break
            if why == Termination.STALLED:  # drop the oscillation, restart from where it began
                pieces[-1] = piece[: max(1, len(piece) - opts.stall_window + 1)]
            stuck = next(p for p in reversed(pieces) if len(p))[-1]
            rng = np.random.default_rng(seed) if rng is None else rng
            if opts.recovery == "subgoal":
                q0, target = stuck, self._subgoal(stuck, rng)
            else:
                q0 = self._kick(stuck, approach, rng)
            recoveries += 1
            piece, why, stats = self._piece(q0, target, max_steps - steps, pieces, prepare=False)
        info = {"steps": float(steps), "field_evals": float(evals), "models": float(len(self.models)),
                "model_states": float(states), "model_flows": float(flows), "recoveries": float(recoveries),
                "rejected_steps": float(rejected)}
        end = next((p[-1] for p in reversed(pieces) if len(p)), start)
        if time.perf_counter() - began > budget_s:
            return PlanResult(Status.TIMEOUT, np.concatenate(pieces), info=info,
                              message="budget exhausted while integrating")
        if why != Termination.REACHED:
            return PlanResult(Status.APPROXIMATE_SOLUTION, np.concatenate(pieces), info=info, message=MESSAGES[why])
        if not self._motion_valid(end, approach):
            return PlanResult(Status.APPROXIMATE_SOLUTION, np.concatenate(pieces), info=info,
                              message="final hop to the goal collides")
        for q in (approach, goal):  # the hop approach -> goal was checked before integrating
            if (q != end).any():
                pieces.append(q[None, :])
                end = q
        return PlanResult(Status.EXACT_SOLUTION, np.concatenate(pieces), first_solution_s=time.perf_counter() - began,
                          info=info)

    def _subgoal(self, q: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A point drawn uniformly from the ball of subgoal_rad (rad) around q within the joint bounds, outside every
        model (at most 50 draws; else q itself, and the next piece heads for the goal from where it stopped)."""
        assert self.problem is not None
        lower, upper = self.problem.bounds.lower, self.problem.bounds.upper
        for _ in range(50):
            direction = rng.normal(size=len(q))
            candidate = q + self.options.subgoal_rad * rng.uniform() ** (1.0 / len(q)) * direction / np.linalg.norm(
                direction)
            if np.all(candidate >= lower) and np.all(candidate <= upper) and not self._inside(candidate):
                return candidate
        return q

    def _kick(self, q: np.ndarray, goal: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A tangential perturbation of recovery_rad at q, perpendicular to the goal direction, outside all models."""
        toward = (goal - q) / max(np.linalg.norm(goal - q), 1e-12)
        for _ in range(20):
            kick = rng.normal(size=len(q))
            kick -= kick.dot(toward) * toward
            candidate = q + self.options.recovery_rad * kick / np.linalg.norm(kick)
            if not self._inside(candidate):
                return candidate
        return q

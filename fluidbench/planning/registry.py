"""Planner presets (planners/*.toml, name = file stem) -> Planner instances.

A preset names either an OMPL geometric planner or a Python class:
    description = "..."               # what it is; say whether it is anytime or stops at its first solution
    planner = "og.RRTstar"            # any ompl.geometric planner by name   -- or --
    impl = "fluidbench.planning.fluid:FluidPlanner"   # module:Class with from_params(name, params)
    anytime = true                    # OMPL only: run to the budget (unless params.cost_threshold)
    checker = "exact"                 # OMPL: "fcl" (python-fcl through the Scene, default) or "exact" (compiled
                                      # planar geometry); impl: a label, "none" (default), "fcl" or "exact"
    resolution_rad = 0.03             # motion-check resolution, rad, or "ompl" (OMPL's default: 1 % of the space's
                                      # extent); default: the problem's resolution_rad. An impl preset gets it as its
                                      # param `resolution_rad` (the fluid planner certifies its streamline at it)
    role = "subject"                  # what the claims do with it (ROLES): "subject" (judged), "baseline" (judged
                                      # against) or "reference" (neither); default: OMPL baseline, impl subject
    [params]                          # planner parameters; an unknown one is an error naming it
Every preset is built (and so validated) before anything runs.

A *resolution variant* ``NAME@RES`` (``rrtconnect_exact@0.03``, ``rrtconnect_exact@ompl``, ``fluid@ompl``) is preset
NAME with its resolution_rad replaced by RES; it is accepted wherever a preset name is (``--planners``) and is its own
``preset``. Both sides take one: an OMPL planner checks its motions at RES, a fluid planner certifies its streamline
and its hops at RES (an impl class that has no ``resolution_rad`` param refuses the variant).
"""

from __future__ import annotations

import dataclasses
import difflib
import importlib
import json
import math
import sys
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fluidbench.planning.contract import Planner
from fluidbench.world.errors import InputError

PROJECT_ROOT = Path(__file__).resolve().parents[2]
MOVED_MODULES = {  # under fluidbench.
    "arm": "world.arm", "geometry": "world.geometry", "scene": "world.scene", "problem": "world.problem",
    "motion": "world.motion", "exact_checker": "world.exact_checker", "errors": "world.errors",
    "planner": "planning.contract", "registry": "planning.registry", "ompl_space": "planning.ompl.space",
    "ompl_planners": "planning.ompl.planners", "fluid.profile": "studies.fluid_profile", "fluid": "planning.fluid",
    "metrics": "bench.metrics", "harness": "bench.harness", "executor": "bench.executor", "store": "bench.store",
    "provenance": "bench.provenance", "results": "bench.results", "dynamic": "bench.dynamic",
    "episodes": "bench.episodes", "report": "analysis.report", "plots": "analysis.plots",
    "export": "analysis.export", "claims": "analysis.claims", "animate": "analysis.animate",
    "arena": "analysis.arena", "scaling": "studies.scaling", "paper": "studies.paper", "bench": "studies.speed",
    "resolution": "studies.resolution", "families": "studies.families", "overhead": "studies.overhead",
    "exact_speed": "studies.exact_speed",
}
"""The flat layout's module paths (before the layer subpackages, 2026-12-15) -> today's, relative to fluidbench: a
preset's ``impl`` (and a result folder's ``planner`` column) written with an old path keeps working."""


def current_impl(impl: str) -> str:
    """``module:Class`` with a moved module's old path (or an old package prefix, fluidbench.fluid.planner) replaced
    by today's (MOVED_MODULES); a path into today's layers (fluidbench.bench.harness, ...) and anything else unchanged."""
    module, colon, name = impl.partition(":")
    parts = module.split(".")
    if parts[0] == "fluidbench" and parts[1:2] not in (["world"], ["planning"], ["bench"], ["analysis"], ["studies"]):
        for n in range(len(parts), 1, -1):
            moved = MOVED_MODULES.get(".".join(parts[1:n]))
            if moved is not None:
                module = ".".join(["fluidbench", moved, *parts[n:]])
                break
    return f"{module}{colon}{name}"


PRESET_FIELDS = ("description", "planner", "impl", "anytime", "checker", "resolution_rad", "role", "params")
ROLES = ("subject", "baseline", "reference")
"""A preset's role in the claims (docs/planners.md): a *subject* is judged (one claims row per claim), a *baseline*
is a candidate for the strongest baseline every subject is judged against, a *reference* is neither (shown in the
tables only: the ``straight`` sanity preset, which does not plan)."""
OMPL_CHECKERS = ("fcl", "exact")
CHECKERS = ("fcl", "exact", "none")
OMPL_DEFAULT_RESOLUTION = "ompl"
"""resolution_rad value that keeps OMPL's own default longest valid segment (1 % of the space's maximum extent)."""
DEFAULT_VARIANTS: tuple[tuple[str, float | str], ...] = (
    ("rrtconnect", 0.03), ("rrtconnect", OMPL_DEFAULT_RESOLUTION),
    ("rrtconnect_exact", 0.03), ("rrtconnect_exact", OMPL_DEFAULT_RESOLUTION),
    ("prm_exact", 0.03), ("prm_exact", OMPL_DEFAULT_RESOLUTION),
    ("fluid", 0.03), ("fluid", OMPL_DEFAULT_RESOLUTION),
)
"""Resolution variants the default suite runs beside every preset file: first-solution planners are cheap to run,
and the strongest configuration of each side of a speed verdict is taken over checkers *and* resolutions
(docs/design.md)."""


class PresetError(InputError):
    """A bad planner preset."""


def default_role(algorithm: str) -> str:
    """The role of a preset that does not say: "baseline" for an og.* planner, "subject" for a Python class."""
    return "subject" if ":" in str(algorithm) else "baseline"


def _role_value(path: Path, value: Any) -> str:
    """A preset's ``role``, checked (PresetError naming the file and the field)."""
    if value not in ROLES:
        raise PresetError(path, "role", f"must be one of {', '.join(ROLES)}, not {value!r}")
    return value


def preset_role(path: str | Path) -> tuple[str, str]:
    """(algorithm, role) of a preset file, read without building its planner (the claims read a result folder's
    presets so): the algorithm as the ``planner`` column spells it, the role given or by :func:`default_role`.
    PresetError for a file that cannot be read or a bad role."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise PresetError(path, "file", f"cannot read the preset: {error}") from None
    if "impl" in data:
        algorithm = current_impl(str(data["impl"]))
    else:
        algorithm = str(data.get("planner", ""))
        algorithm = algorithm if algorithm.startswith("og.") else f"og.{algorithm}"
    return algorithm, _role_value(path, data.get("role", default_role(algorithm)))


@dataclass(frozen=True)
class Preset:
    """One planner preset: `name` (file stem, the `preset` column), `algorithm` (the `planner` column)."""

    name: str
    path: Path
    description: str
    algorithm: str
    anytime: bool
    params: dict[str, Any] = field(default_factory=dict)
    checker: str = "fcl"
    resolution_rad: float | str | None = None
    role: str = ""
    """subject, baseline or reference (ROLES); empty: :func:`default_role` of the algorithm."""

    def __post_init__(self) -> None:
        if not self.role:
            object.__setattr__(self, "role", default_role(self.algorithm))

    @property
    def is_ompl(self) -> bool:
        """True for an og.* planner (planner = ...), False for a Python class (impl = ...)."""
        return ":" not in self.algorithm

    def with_resolution(self, resolution: float | str) -> Preset:
        """The resolution variant NAME@RES (PresetError for a Python class that takes no ``resolution_rad``)."""
        value = _resolution_value(self.path, "resolution_rad", resolution)
        variant = dataclasses.replace(self, name=f"{split_variant(self.name)[0]}@{_resolution_text(value)}",
                                      resolution_rad=value)
        if not self.is_ompl:
            variant.build()  # an impl class without the param refuses here, naming it
        return variant

    def motion_resolution(self, problem: Any) -> float:
        """The motion-check resolution this preset plans with on ``problem``, rad (the ``resolution_rad`` column):
        OMPL's longest valid segment for RES (:func:`fluidbench.planning.ompl.space.motion_resolution`), for the
        OMPL and the fluid planners alike."""
        if self.resolution_rad is None:
            return float(problem.resolution_rad)
        from fluidbench.planning.ompl.space import motion_resolution

        return motion_resolution(problem, self.resolution_rad)

    def params_json(self) -> str:
        """The params as canonical JSON (the `params` column)."""
        return json.dumps(self.params, sort_keys=True)

    @classmethod
    def from_class(cls, planner: type, name: str | None = None) -> Preset:
        """The preset of a planner class given directly (``run_suite(problems, [MyPlanner])``): named by its
        ``name`` class attribute (else the class name), ``impl`` = its module:Class, no params; its ``checker`` and
        ``anytime`` class attributes if it has them (defaults "none", False); role "subject" (the claims read roles
        from preset files: a class given directly has none). The class must be importable by that path where the
        runs execute: defined at module level (a script's or notebook's own classes count: worker processes are
        forked from it)."""
        impl = f"{planner.__module__}:{planner.__qualname__}"
        where = Path(getattr(sys.modules.get(planner.__module__), "__file__", None) or planner.__module__)
        if "<locals>" in planner.__qualname__:
            raise PresetError(where, "impl", f"{impl} is defined inside a function: define it at module level so "
                                             "that worker processes can import it")
        label = name or getattr(planner, "name", None)
        label = label if isinstance(label, str) and label else planner.__name__
        checker = getattr(planner, "checker", "none")
        if checker not in CHECKERS:
            raise PresetError(where, "checker", f"must be one of {', '.join(CHECKERS)}, not {checker!r}")
        return cls(label, where, (planner.__doc__ or "").strip().split("\n")[0], impl,
                   bool(getattr(planner, "anytime", False)), {}, checker, role="subject")

    def build(self) -> Planner:
        """A fresh planner instance for this preset (raises PresetError naming the field).

        An ``impl`` class is made by its ``from_params(name, params)`` if it has one, else by ``Class(**params)``.
        Its module is imported from sys.path, else from the preset file's folder (a planner module beside its
        preset needs no PYTHONPATH)."""
        if ":" in self.algorithm:
            cls = _import_class(self.algorithm, self.path)
            params = dict(self.params)
            if self.resolution_rad is not None:  # a resolution variant (or field) of an impl preset: a param
                params["resolution_rad"] = self.resolution_rad
            try:
                planner = cls.from_params(self.name, params) if hasattr(cls, "from_params") else cls(**params)
            except (TypeError, ValueError) as error:
                if not hasattr(cls, "from_params"):
                    raise PresetError(self.path, "impl", f"{self.algorithm!r} has no from_params(name, params), and "
                                                         f"{cls.__name__}(**params) failed: {error}") from None
                where = "resolution_rad" if self.resolution_rad is not None and "resolution_rad" in str(error) \
                    else "params"
                raise PresetError(self.path, where, str(error)) from None
            if self.resolution_rad is not None and hasattr(planner, "resolution_rule"):
                from fluidbench.planning.ompl.space import motion_resolution

                planner.resolution_rule = motion_resolution  # RES -> rad by OMPL's rule, as for an OMPL preset
            return planner
        from fluidbench.planning.ompl.planners import OmplPlanner

        try:
            return OmplPlanner(planner=self.algorithm, params=dict(self.params), anytime=self.anytime, name=self.name,
                               checker=self.checker, resolution_rad=self.resolution_rad)
        except (TypeError, ValueError) as error:
            where = "params" if "param" in str(error) else "planner"
            raise PresetError(self.path, where, str(error)) from None


def _import_class(impl: str, preset_path: Path) -> type:
    """The class ``module:Class`` names, its module imported from sys.path or else from the folder of the preset
    file (which is then added to sys.path, so forked worker processes find it too); PresetError naming `impl`."""
    module_name, _, class_name = impl.partition(":")
    try:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as error:
            folder = str(Path(preset_path).resolve().parent)
            top = module_name.split(".")[0]
            beside = (Path(folder) / f"{top}.py").is_file() or (Path(folder) / top).is_dir()
            if error.name != top or not beside:
                raise
            if folder not in sys.path:
                sys.path.append(folder)
            module = importlib.import_module(module_name)
        obj = module
        for part in class_name.split("."):
            obj = getattr(obj, part)
        return obj
    except Exception as error:  # noqa: BLE001 - any failure to import a user module is bad input
        raise PresetError(preset_path, "impl", f"cannot import {impl!r}: {error}") from None


def default_preset_dir() -> Path:
    """planners/ in the current directory if present, else the project's own planners/."""
    local = Path("planners")
    return local if local.is_dir() else PROJECT_ROOT / "planners"


def load_preset(path: str | Path) -> Preset:
    """Read and check one preset file (it is also built once, so bad params fail here)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise PresetError(path, "file", "no such preset file") from None
    except UnicodeDecodeError as error:
        raise PresetError(path, "file", f"not UTF-8 text ({error.reason})") from None
    except tomllib.TOMLDecodeError as error:
        raise PresetError(path, "toml", str(error)) from None
    unknown = sorted(set(data) - set(PRESET_FIELDS))
    if unknown:
        raise PresetError(path, unknown[0], f"unknown field (allowed: {', '.join(PRESET_FIELDS)})")
    if ("planner" in data) == ("impl" in data):
        raise PresetError(path, "planner", "give exactly one of `planner` (an og.* name) or `impl` (module:Class)")
    key = "planner" if "planner" in data else "impl"
    algorithm = data[key]
    if not isinstance(algorithm, str) or not algorithm:
        raise PresetError(path, key, "must be a non-empty string")
    if key == "impl" and ":" not in algorithm:
        raise PresetError(path, "impl", f"must look like module:Class, not {algorithm!r}")
    if key == "planner" and not algorithm.startswith("og."):
        algorithm = f"og.{algorithm}"
    if key == "impl":
        algorithm = current_impl(algorithm)
    anytime = data.get("anytime", False)
    if not isinstance(anytime, bool):
        raise PresetError(path, "anytime", "must be true or false")
    params = data.get("params", {})
    if not isinstance(params, dict):
        raise PresetError(path, "params", "must be a table")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise PresetError(path, "description", "must be a string")
    allowed = OMPL_CHECKERS if key == "planner" else CHECKERS
    checker = data.get("checker", "fcl" if key == "planner" else "none")
    if checker not in allowed:
        raise PresetError(path, "checker", f"must be one of {', '.join(allowed)}, not {checker!r}")
    if "resolution_rad" in params:  # one source for the planner and the resolution_rad column
        raise PresetError(path, "params", "resolution_rad is a preset field (resolution_rad = ...), not a param")
    resolution = data.get("resolution_rad")
    if resolution is not None:
        resolution = _resolution_value(path, "resolution_rad", resolution)
    role = _role_value(path, data.get("role", default_role(algorithm)))
    preset = Preset(path.stem, path, description, algorithm, anytime, params, checker, resolution, role)
    preset.build()
    return preset


def _resolution_value(path: Path, field_name: str, value: Any) -> float | str:
    """A motion resolution: a finite number of rad > 0, or "ompl" (OMPL's default); PresetError otherwise."""
    if isinstance(value, str) and value.strip().lower() == OMPL_DEFAULT_RESOLUTION:
        return OMPL_DEFAULT_RESOLUTION
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if isinstance(value, bool) or not (math.isfinite(number) and number > 0):
        raise PresetError(path, field_name, f"must be a positive number of rad or \"{OMPL_DEFAULT_RESOLUTION}\", "
                                            f"not {value!r}")
    return number


def _resolution_text(value: float | str) -> str:
    return value if isinstance(value, str) else f"{value:g}"


def split_variant(name: str) -> tuple[str, str | None]:
    """"rrtconnect_exact@0.03" -> ("rrtconnect_exact", "0.03"); a plain name -> (name, None)."""
    base, sep, resolution = str(name).partition("@")
    return base, (resolution if sep else None)


def available_presets(directory: Path | None = None) -> dict[str, Path]:
    """Preset name -> file, for every *.toml in the preset directory."""
    directory = directory or default_preset_dir()
    return {p.stem: p for p in sorted(directory.glob("*.toml"))}


def resolve_presets(names: Sequence[str] | None, directory: Path | None = None) -> list[Preset]:
    """Presets by name, NAME@RES resolution variant or path to a .toml; None = the default suite: every preset file
    plus DEFAULT_VARIANTS. Unknown names raise PresetError listing the known ones."""
    known = available_presets(directory)
    if not names:
        presets = [load_preset(p) for p in known.values()]
        by_name = {p.name: p for p in presets}
        return presets + [by_name[base].with_resolution(res) for base, res in DEFAULT_VARIANTS if base in by_name]
    presets = []
    where = directory or default_preset_dir()
    for name in names:
        base, resolution = split_variant(name)
        if base.endswith(".toml"):
            preset = load_preset(base)
        elif base in known:
            preset = load_preset(known[base])
        else:
            close = difflib.get_close_matches(base, list(known), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise PresetError(where, "--planners", f"unknown preset {base!r}{hint} (known: {', '.join(known) or 'none'})")
        if resolution is not None:
            try:
                preset = preset.with_resolution(resolution)
            except PresetError as error:
                raise PresetError(where, "--planners", f"{name!r}: {error.reason}") from None
        presets.append(preset)
    return presets

"""Planner presets (planners/*.toml, name = file stem) -> Planner instances.

A preset names either an OMPL geometric planner or a Python class:
    description = "..."               # what it is; say whether it is anytime or stops at its first solution
    planner = "og.RRTstar"            # any ompl.geometric planner by name   -- or --
    impl = "fluidbench.fluid:FluidPlanner"   # module:Class with from_params(name, params)
    anytime = true                    # OMPL only: run to the budget (unless params.cost_threshold)
    [params]                          # planner parameters; an unknown one is an error naming it
Every preset is built (and so validated) before anything runs.
"""

from __future__ import annotations

import importlib
import json
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fluidbench.errors import InputError
from fluidbench.planner import Planner

PROJECT_ROOT = Path(__file__).resolve().parents[1]
PRESET_FIELDS = ("description", "planner", "impl", "anytime", "params")


class PresetError(InputError):
    """A bad planner preset."""


@dataclass(frozen=True)
class Preset:
    """One planner preset: `name` (file stem, the `preset` column), `algorithm` (the `planner` column)."""

    name: str
    path: Path
    description: str
    algorithm: str
    anytime: bool
    params: dict[str, Any] = field(default_factory=dict)

    def params_json(self) -> str:
        """The params as canonical JSON (the `params` column)."""
        return json.dumps(self.params, sort_keys=True)

    def build(self) -> Planner:
        """A fresh planner instance for this preset (raises PresetError naming the field)."""
        if ":" in self.algorithm:
            module_name, _, class_name = self.algorithm.partition(":")
            try:
                cls = getattr(importlib.import_module(module_name), class_name)
            except Exception as error:  # noqa: BLE001 - any failure to import a user module is bad input
                raise PresetError(self.path, "impl", f"cannot import {self.algorithm!r}: {error}") from None
            if not hasattr(cls, "from_params"):
                raise PresetError(self.path, "impl", f"{self.algorithm!r} has no from_params(name, params)")
            try:
                return cls.from_params(self.name, dict(self.params))
            except (TypeError, ValueError) as error:
                raise PresetError(self.path, "params", str(error)) from None
        from fluidbench.ompl_planners import OmplPlanner

        try:
            return OmplPlanner(planner=self.algorithm, params=dict(self.params), anytime=self.anytime, name=self.name)
        except (TypeError, ValueError) as error:
            where = "params" if "param" in str(error) else "planner"
            raise PresetError(self.path, where, str(error)) from None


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
    anytime = data.get("anytime", False)
    if not isinstance(anytime, bool):
        raise PresetError(path, "anytime", "must be true or false")
    params = data.get("params", {})
    if not isinstance(params, dict):
        raise PresetError(path, "params", "must be a table")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise PresetError(path, "description", "must be a string")
    preset = Preset(path.stem, path, description, algorithm, anytime, params)
    preset.build()
    return preset


def available_presets(directory: Path | None = None) -> dict[str, Path]:
    """Preset name -> file, for every *.toml in the preset directory."""
    directory = directory or default_preset_dir()
    return {p.stem: p for p in sorted(directory.glob("*.toml"))}


def resolve_presets(names: Sequence[str] | None, directory: Path | None = None) -> list[Preset]:
    """Presets by name (or path to a .toml); None = every preset. Unknown names raise PresetError listing them."""
    known = available_presets(directory)
    if not names:
        return [load_preset(p) for p in known.values()]
    presets = []
    for name in names:
        if name.endswith(".toml"):
            presets.append(load_preset(name))
        elif name in known:
            presets.append(load_preset(known[name]))
        else:
            where = directory or default_preset_dir()
            raise PresetError(where, "--planners", f"unknown preset {name!r} (known: {', '.join(known) or 'none'})")
    return presets

"""Whether a preset's setup can be shared by a group of runs: set up once, it must not draw from OMPL's seed
generator (:func:`draws_ompl_seeds`), or the runs could not each be seeded as in a fresh process
(:func:`shared_setup`)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

from fluidbench.bench.harness import set_up
from fluidbench.planning.registry import Preset

T = TypeVar("T")


_PROBE_SEED = 271828


def draws_ompl_seeds(action: Callable[[], T]) -> tuple[T, bool]:
    """``action()``, and whether it drew from OMPL's seed generator (made an RNG), in any process: RNG.setSeed restarts
    the generator's sequence even after seeds were drawn (ompl/util/src/RandomNumbers.cpp: sGen_.seed(seed)), so
    the first RNG made after the action starts the sequence exactly when the action made none."""
    from ompl import util as ou

    ou.RNG.setSeed(_PROBE_SEED)
    result = action()
    after = ou.RNG().uniform01()
    ou.RNG.setSeed(_PROBE_SEED)
    return result, after != ou.RNG().uniform01()


DRAWS_RNG = "draws from OMPL's RNG"


def shared_setup(preset: Preset, problem: Any) -> tuple[tuple[Any, float, str] | None, str]:
    """The preset set up on the problem for a group of runs to share, timed (setup_s), or (None, why not): "setup
    failed", or "draws from OMPL's RNG" (the runs could then not be seeded as each in a fresh process). Call before
    the group's first run is seeded."""
    planner, drew = draws_ompl_seeds(lambda: set_up(preset, problem))
    if planner[0] is None:
        return None, "setup failed"
    if drew:
        return None, DRAWS_RNG
    return planner, ""

"""Setup against the number of links for one box beside two walls: the 3-link ray-cast lattice (fluid.raycast) at
n = 2 and 3 against the n-link models (fluid.nd_field, whose pieces come per solve: fluid.nd_pieces) at n = 2..7
(docs/design.md, "The flow in n dimensions"). `python -m fluidbench.studies.piece_setup` prints the table."""

from __future__ import annotations

import time

import numpy as np

from fluidbench.planning.fluid import nd_field
from fluidbench.planning.fluid.raycast import obstacle_pieces
from fluidbench.world.scene import Box


def setup_growth(repeats: int = 5) -> list[dict]:
    """Setup (median CPU ms of `repeats` warm builds) of one box beside two walls (nd_field.two_walls): the 3-link
    ray-cast lattice (fluid.raycast.obstacle_pieces, the box only) at n = 2 and 3, and the n-link models
    (nd_field.build_models: walls' images, planes, slabs, the box's block) at n = 2..7."""
    box = Box((0.4, 1.9), (0.4, 0.3), 0.3)
    out = []
    for n in range(2, 8):
        arm, walls = nd_field.two_walls(n)
        lower, upper = np.full(n, -np.pi), np.full(n, np.pi)
        builds = {"n-link models": lambda: nd_field.build_models(arm.links, arm.width, [*walls, box], lower, upper)}
        if n <= 3:
            builds["3-link lattice"] = lambda: obstacle_pieces(arm, box, 0, lower, upper, 0.005, 1.0)
        for scheme, build in builds.items():
            built = build()
            times = []
            for _ in range(repeats):
                began = time.process_time()
                build()
                times.append(time.process_time() - began)
            count = len(built[1]) if scheme == "3-link lattice" else len(built.names)
            out.append({"scheme": scheme, "n": n, "ms": 1e3 * float(np.median(times)), "models": count})
    return out


if __name__ == "__main__":
    print("| scheme | n | setup ms CPU | models (lattice: the box's pieces) |")
    print("|:--|--:|--:|--:|")
    for r in setup_growth():
        print(f"| {r['scheme']} | {r['n']} | {r['ms']:.2f} | {r['models']} |")

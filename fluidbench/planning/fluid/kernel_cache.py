"""A numba cache directory keyed by the kernels' source, so a cached kernel never outlives a change to a callee.

numba's `cache=True` invalidates a cached function only when its *own* file changes; integrate.py inlines maps.py and
flow.py, so editing (or upgrading) one of those would silently reuse stale machine code. Keying the directory by a
hash of every kernel module's source removes that hazard. A user-set NUMBA_CACHE_DIR is respected.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba

KERNEL_MODULES = ("flow.py", "linkset.py", "maps.py", "superposition.py", "integrate.py", "raycast.py", "streamline.py",
                  "settings.py", "layout.py", "tables.py", "nd_flow.py", "nd_maps.py", "nd_pieces.py",
                  "nd_field.py", "../../world/exact_checker.py")
"""Kernel sources, relative to this package: its own and the exact checker's, which streamline.py calls."""


def kernel_source_hash() -> str:
    """Short SHA-256 of the kernel modules' source files."""
    digest = hashlib.sha256()
    here = Path(__file__).parent
    for name in KERNEL_MODULES:
        digest.update((here / name).read_bytes())
    return digest.hexdigest()[:16]


def configure() -> None:
    """Point numba's cache at a directory for this exact kernel source (unless the user chose one)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "fluidbench"
    numba.config.CACHE_DIR = str(base / f"numba-{kernel_source_hash()}")

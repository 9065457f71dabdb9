"""The slots of a fluid model's parameter row and work row, by name (the row layouts of :mod:`maps`' docstring).

One home below every kernel module that reads them (maps, tables, superposition, integrate): maps imports tables,
so the layout cannot live in maps. numba compiles these as constants into the kernels: kernel_cache keys on this file.
"""

from __future__ import annotations

ROW = 10
"""Entries of a model's params row."""
# slots of a model's params row: the ball's radius R and the shell's outer radius R_out; the wall sets' link lengths l
# (an ellipsoid's radii r) from ROW_LINKS and k; a WALL_TABLE's table block; the first table row of a RAY_LINK's or
# STAR_TABLE's block; an identity kind's axis a, side sign and plane b (a slab: low, high)
ROW_LINKS, ROW_K, ROW_RADIUS, ROW_OUTER, ROW_TABLE = 3, 6, 7, 8, 9
ROW_BLOCK = 3
ROW_AXIS, ROW_SIGN, ROW_VALUE, ROW_HIGH = 3, 4, 5, 6
AUX = 13
"""Entries of a model's aux (work) row."""
# slots of a model's aux (model_state): u from AUX_U and g from AUX_G (dim entries each), h', h / r, beta / r, the
# normal grad_q d from AUX_NORMAL (dim entries), rho
AUX_U, AUX_G, AUX_DH, AUX_HR, AUX_BR, AUX_NORMAL, AUX_RHO = 0, 3, 6, 7, 8, 9, 12

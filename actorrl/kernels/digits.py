"""Lengths of the JSON encodings of integer tables and counts uploads, compiled.

The byte accounting counts every message with the length of its wire encoding (compact
JSON). For the integer tables of uploads and policies that length is a matter of counting
decimal digits, which these kernels do without building any text; the runtime's message
module adds the fixed parts of each message.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

EXACT_FLOATS = 2.0**53
"""Non-negative integral floats below this are encoded as their digits and ``.0``."""


@nb.njit(cache=True, inline="always")
def digits_of(x: int) -> int:
    """The number of decimal digits of a non-negative integer."""
    total = 1
    while x >= 10:
        x //= 10
        total += 1
    return total


@nb.njit(cache=True)
def digit_count(values: np.ndarray) -> int:
    """The total number of decimal digits of non-negative integers (a 1-d array)."""
    total = 0
    for x in values:
        total += digits_of(x)
    return total


@nb.njit(cache=True)
def table_chars(table: np.ndarray, lists: int) -> int:
    """What JSON lists of integer lists add to ``[]`` each: ``table``'s rows (``[x,...,x]``
    each) split into ``lists`` non-empty lists (``n - 1`` commas inside a list of ``n``)."""
    n, width = table.shape
    return n * (width + 2) + digit_count(table.reshape(-1)) - lists


@nb.njit(cache=True)
def counts_chars(agent: int, steps: int, rows: np.ndarray, pairs: np.ndarray,
                 sums: np.ndarray) -> int:
    """The characters an upload of epoch 0 by ``agent`` (``steps`` samples, its ``rows``,
    ``pairs`` and reward ``sums``) adds to the encoding of ``Counts(0, 0, 0, [], [], [])``,
    or -1 if a sum is not an integral float in ``[+0, 2**53)`` (whose encoding is its
    digits and ``.0``; other floats are left to the encoder)."""
    total = 0
    for x in sums:
        if not (0.0 <= x < EXACT_FLOATS) or x != np.floor(x) or math.copysign(1.0, x) < 0:
            return -1  # (-0.0 is written "-0.0")
        total += digits_of(int(x)) + 3  # "d.0" and a comma (one comma fewer below)
    if sums.shape[0]:
        total -= 1
    return (total + digits_of(agent) + digits_of(steps) - 2
            + table_chars(rows, min(rows.shape[0], 1)) + table_chars(pairs, min(pairs.shape[0], 1)))

"""Checks of user values shared by the commands, events and scenarios."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from twmr.exceptions import InputError, InputTypeError


def number(owner: str, name: str, value: Any, *, minimum: float | None = None) -> float:
    """``value`` as a finite float, or an error naming ``owner.name``.

    ``bool`` is refused although Python counts it as an ``int``: ``True`` is
    never meant as a quantity.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(
        value, (int, float, np.integer, np.floating)
    ):
        raise InputTypeError(f"{owner} `{name}` must be a number, got {type(value).__name__}")
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"{owner} `{name}` must be finite, got {v!r}")
    if minimum is not None and v < minimum:
        raise InputError(f"{owner} `{name}` must be >= {minimum:g}, got {v!r}")
    return v

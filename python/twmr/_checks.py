"""Checks of user values shared by the commands, events and scenarios, of
the files the user names, and of the optional dependencies."""

from __future__ import annotations

import importlib
import math
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from twmr.exceptions import ConfigError, InputError, InputTypeError


def read_text(path: Path, what: str, encoding: str = "utf-8") -> str:
    """The text of the user's file ``path``.

    Parameters
    ----------
    path : Path
        The file.
    what : str
        What the file holds, for the message (``"parameters"``).
    encoding : str, default "utf-8"
        Its encoding (``"utf-8-sig"`` drops a byte-order mark).

    Returns
    -------
    str
        The file's text.

    Raises
    ------
    twmr.exceptions.ConfigError
        ``"<path>: cannot read <what>: <why>"`` when it cannot be read or is
        not UTF-8 text.
    """
    try:
        return path.read_text(encoding=encoding)
    except (OSError, UnicodeDecodeError) as e:
        why = e.strerror if isinstance(e, OSError) else "not UTF-8 text"
        raise ConfigError(f"{path}: cannot read {what}: {why}") from None


def optional_module(name: str, needs: str) -> ModuleType:
    """The optional dependency ``name``, imported.

    Parameters
    ----------
    name : str
        The module's name.
    needs : str
        The message of the error without it: what needs it, how to install it.

    Returns
    -------
    ModuleType
        The module.

    Raises
    ------
    ImportError
        With ``needs``, the module's own ImportError as its cause, when it
        cannot be imported.
    """
    try:
        return importlib.import_module(name)
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError(needs) from e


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

"""Checks of user values shared by the commands, events and scenarios, of
the files the user names, and of the optional dependencies."""

from __future__ import annotations

import importlib
import math
import os
import stat
import tomllib
from pathlib import Path
from types import ModuleType
from typing import Any, BinaryIO

from twmr._rust import core as _core
from twmr.exceptions import ConfigError, InputError, InputTypeError

MAX_TEXT_BYTES = 256 * 2**20
"""The largest user text file twmr reads (bytes): 256 MiB, ten million
samples of a CSV command at about 25 bytes a row."""

MAX_TOML_BYTES = 64 * 2**20
"""The largest TOML text twmr parses (bytes): 64 MiB, a scenario with about
a million inline waypoints (Python's TOML parser reads about 5 MB a second)."""
MAX_TOML_DEPTH = 32
"""The deepest nesting of TOML arrays and inline tables twmr parses
(Python's parser recurses once per level)."""
MAX_TOML_KEY_PARTS = 32
"""The most parts of one TOML key (``a.b.c`` has 3; a table header's key
counts too): the parser's work grows with the square of it."""


def user_path(path: Any, what: str) -> Path:
    """``path`` as a :class:`~pathlib.Path`, checked.

    Raises
    ------
    twmr.exceptions.InputTypeError
        ``path`` is not a ``str`` or ``os.PathLike``.
    twmr.exceptions.ConfigError
        It holds a null byte (no file system accepts one).
    """
    if not isinstance(path, (str, os.PathLike)):
        raise InputTypeError(f"the {what}: expected a path, got {type(path).__name__}")
    try:
        p = Path(path)
    except TypeError:  # an os.PathLike whose __fspath__ gives bytes
        raise InputTypeError(f"the {what}: expected a path of text, got bytes") from None
    if "\0" in str(p):
        raise ConfigError(f"{str(p)!r}: cannot use it for {what}: the path holds a null byte")
    return p


_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def _not_regular(mode: int) -> str | None:
    """What a file of ``mode`` is if it is not a regular file, else None."""
    if stat.S_ISREG(mode):
        return None
    return next((name for test, name in _KINDS if test(mode)), "a special file")


def open_regular(path: Any, what: str) -> BinaryIO:
    """The user's file ``path``, opened for reading in binary, if it is a
    regular file.

    A FIFO, a device (``/dev/zero``, a terminal), a socket or a folder is
    refused: checked from the path before opening (so nothing is opened that
    would block or act), and again on the open file (so the path cannot be
    swapped in between). The open does not block on a FIFO.

    Raises
    ------
    twmr.exceptions.ConfigError
        ``"<path>: cannot read <what>: <why>"``.
    twmr.exceptions.InputTypeError
        ``path`` is not a path.
    """
    p = user_path(path, what)

    def refuse(why: str) -> ConfigError:
        return ConfigError(f"{p}: cannot read {what}: {why}")

    try:
        kind = _not_regular(os.stat(p).st_mode)
        if kind is not None:
            raise refuse(f"it is {kind}, not a regular file")
        flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
        fd = os.open(p, flags | getattr(os, "O_BINARY", 0) | getattr(os, "O_CLOEXEC", 0))
    except OSError as e:
        raise refuse(e.strerror or type(e).__name__) from None
    try:
        kind = _not_regular(os.fstat(fd).st_mode)
        if kind is not None:
            raise refuse(f"it is {kind}, not a regular file")
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_bytes(path: Any, what: str, *, max_bytes: int = MAX_TEXT_BYTES) -> bytes:
    """The bytes of the user's regular file ``path``, at most ``max_bytes``.

    The size is checked twice: from the file's size before reading (a larger
    file is not read at all), and while reading (the files of ``/proc``
    declare a size of 0), so that at most ``max_bytes + 1`` bytes are read.

    Raises
    ------
    twmr.exceptions.ConfigError
        Not a regular file (:func:`open_regular`), unreadable, or larger than
        ``max_bytes``.
    """
    with open_regular(path, what) as f:
        p = Path(path)
        try:
            size = os.fstat(f.fileno()).st_size
            if size > max_bytes:
                raise ConfigError(
                    f"{p}: cannot read {what}: {size} bytes, more than the "
                    f"{max_bytes} twmr reads (twmr._checks.MAX_TEXT_BYTES)"
                )
            data = f.read(max_bytes + 1)
        except OSError as e:
            raise ConfigError(f"{p}: cannot read {what}: {e.strerror}") from None
    if len(data) > max_bytes:
        raise ConfigError(
            f"{p}: cannot read {what}: more than the {max_bytes} bytes twmr reads "
            "(twmr._checks.MAX_TEXT_BYTES)"
        )
    return data


def read_text(
    path: Path, what: str, encoding: str = "utf-8", *, max_bytes: int = MAX_TEXT_BYTES
) -> str:
    """The text of the user's file ``path``.

    Parameters
    ----------
    path : Path
        The file.
    what : str
        What the file holds, for the message (``"parameters"``).
    encoding : str, default "utf-8"
        Its encoding (``"utf-8-sig"`` drops a byte-order mark).
    max_bytes : int, default MAX_TEXT_BYTES
        A larger file is refused (see :func:`read_bytes`).

    Returns
    -------
    str
        The file's text.

    Raises
    ------
    twmr.exceptions.ConfigError
        ``"<path>: cannot read <what>: <why>"`` when it cannot be read, is not
        a regular file (a FIFO, a device), is not UTF-8 text, or is larger
        than ``max_bytes``.
    """
    data = read_bytes(path, what, max_bytes=max_bytes)
    try:
        return data.decode(encoding)
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: cannot read {what}: not UTF-8 text") from None


_TRIPLE = ('"""', "'''")


def _string_end(text: str, i: int) -> int:
    """The index just after the TOML string that starts at ``i``."""
    c, n = text[i], len(text)
    quote = text[i : i + 3]
    if quote in _TRIPLE:
        j = i + 3
        while True:
            j = text.find(quote, j)
            if j < 0:
                return n
            if c == "'" or not _escaped(text, j):
                break
            j += 1
        # Up to two quotes more belong to the string (`"""a"""""`).
        k = j + 3
        while k < n and k < j + 5 and text[k] == c:
            k += 1
        return k
    j = i + 1
    while j < n and text[j] != c and text[j] != "\n":
        j += 2 if c == '"' and text[j] == "\\" else 1
    return min(j + 1, n)


def _escaped(text: str, i: int) -> bool:
    """Whether the character at ``i`` follows an odd run of backslashes."""
    k = i
    while k > 0 and text[k - 1] == "\\":
        k -= 1
    return (i - k) % 2 == 1


def check_toml(text: str, source: str) -> None:
    """Refuse TOML text that would take Python's parser too long or too
    deep, before it is parsed: more than :data:`MAX_TOML_BYTES`, arrays and
    inline tables nested deeper than :data:`MAX_TOML_DEPTH`, or a key of more
    than :data:`MAX_TOML_KEY_PARTS` parts.

    One pass over the text that skips strings and comments and counts the
    dots of each run of words and dots (a key's parts; a number or a time has
    at most one dot).

    Raises
    ------
    twmr.exceptions.ConfigError
        ``"<source>: line <n>: TOML ..."``.
    """
    if len(text) > MAX_TOML_BYTES // 4 and len(text.encode("utf-8", "replace")) > MAX_TOML_BYTES:
        raise ConfigError(
            f"{source}: TOML text of more than {MAX_TOML_BYTES} bytes (twmr._checks.MAX_TOML_BYTES)"
        )
    depth = dots = 0
    line = 1
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
            dots = 0
        elif c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        elif c in "\"'":
            j = _string_end(text, i)
            line += text.count("\n", i, j)
            i = j
            continue
        elif c in "[{":
            depth += 1
            dots = 0
            if depth > MAX_TOML_DEPTH:
                raise ConfigError(
                    f"{source}: line {line}: TOML nested deeper than {MAX_TOML_DEPTH} levels "
                    "(twmr._checks.MAX_TOML_DEPTH)"
                )
        elif c in "]},=":
            depth = max(depth - 1, 0) if c in "]}" else depth
            dots = 0
        elif c == ".":
            dots += 1
            if dots >= MAX_TOML_KEY_PARTS:
                raise ConfigError(
                    f"{source}: line {line}: a TOML key of more than {MAX_TOML_KEY_PARTS} "
                    "parts (twmr._checks.MAX_TOML_KEY_PARTS)"
                )
        i += 1


def toml_loads(text: str, source: str) -> dict[str, Any]:
    """``tomllib.loads(text)`` after :func:`check_toml`.

    Raises
    ------
    twmr.exceptions.ConfigError
        The limits of :func:`check_toml`, or ``"<source>: TOML syntax error:
        ..."`` (one line).
    """
    check_toml(text, source)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{source}: TOML syntax error: {e}") from None
    except RecursionError:  # pragma: no cover - check_toml refuses what nests this deep
        raise ConfigError(f"{source}: TOML nested too deeply") from None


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


def number(
    owner: str, name: str, value: Any, *, minimum: float | None = None, infinite: bool = False
) -> float:
    """``value`` as a float, or an error naming ``owner`` and ``name``.

    The binding's one converter (``twmr._core.to_number``, the one the
    controllers' options and the simulator's arguments go through): ``bool``,
    complex numbers, strings, and arrays other than a 0-d one of a real
    dtype are refused (``InputTypeError``); so are NaN, an infinity unless
    ``infinite``, and an integer too large for a float (``InputError``).
    """
    if type(value) is float and math.isfinite(value):
        v = value  # what the converter returns for a finite float, without the call
    else:
        what = f"{owner} `{name}`" if owner else f"`{name}`"
        v = float(_core.to_number(value, what, "or_inf" if infinite else "yes"))
    if minimum is not None and v < minimum:
        what = f"{owner} `{name}`" if owner else f"`{name}`"
        raise InputError(f"{what} must be >= {minimum:g}, got {v!r}")
    return v


def count(owner: str, name: str, value: Any, *, maximum: int = 2**64 - 1) -> int:
    """``value`` as a whole number from 0 to ``maximum``, or an error naming
    ``owner`` and ``name``: the binding's converter (``twmr._core.to_count``),
    which refuses ``bool``, floats, complex numbers and arrays other than a
    0-d integer one."""
    what = f"{owner} `{name}`" if owner else f"`{name}`"
    return int(_core.to_count(value, what, maximum))


def flag(owner: str, name: str, value: Any) -> bool:
    """``value`` as ``True`` or ``False`` (a Python or numpy bool), or an
    ``InputTypeError`` naming ``owner`` and ``name``."""
    what = f"{owner} `{name}`" if owner else f"`{name}`"
    return bool(_core.to_flag(value, what))

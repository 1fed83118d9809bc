"""The files of a :class:`~twmr.SimResult`: npz (``save`` / ``load``), CSV and pandas.

The functions here are the work of the methods :meth:`SimResult.save`,
:meth:`SimResult.load`, :meth:`SimResult.to_csv` and
:meth:`SimResult.to_pandas`; they are registered as those methods' hooks
(:mod:`twmr._hooks`) when this module is imported, which ``import twmr``
does. A saved result keeps its scenario as a scenario file
(:mod:`twmr.config`).
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from twmr import config
from twmr._checks import open_regular, user_path
from twmr.controllers import _plain
from twmr.exceptions import ConfigError, TwmrError
from twmr.params import RobotParams
from twmr.result import (
    _ARRAYS,
    SimResult,
    load_hook,
    save_hook,
    to_csv_hook,
    to_pandas_hook,
)

_FORMAT = 2
"""Version of :meth:`SimResult.save`'s files: 2 added ``tau_command``."""
_SHAPES = {
    "t": 0,
    "command": 2,
    "state": 8,
    "pose": 2,
    "tau": 3,
    "tau_command": 3,
    "f_d": 0,
    "u_pfc": 0,
    "u_limited": 0,
    "estimates": 3,
    "load_estimate": 0,
}
MAX_LOAD_BYTES = 4 * 10**9
"""The most bytes :meth:`SimResult.load` decompresses (a run of the longest
duration the simulator allows, ``twmr_core::sim::MAX_TICKS`` ticks, takes
about 2.2 GB); a file that declares more is refused before it is read."""
_MAX_META_BYTES = 64 * 2**20


@to_pandas_hook.implement
def to_pandas(result: SimResult) -> Any:
    """The log as a ``pandas.DataFrame`` indexed by ``t`` (s), one column
    per signal of :data:`twmr.result.COLUMNS`; ``df.attrs`` holds the metrics.

    Raises
    ------
    ImportError
        pandas is missing (a dependency of twmr: ``pip install pandas``).
    """
    try:
        import pandas as pd  # type: ignore[import-untyped, import-not-found, unused-ignore]
    except ImportError:
        raise ImportError(
            "SimResult.to_pandas needs pandas (a dependency of twmr, missing here): "
            "pip install pandas"
        ) from None
    cols = result.columns()
    t = cols.pop("t")
    df = pd.DataFrame(cols, index=pd.Index(t, name="t"))
    df.attrs.update(result.metrics())
    return df


@to_csv_hook.implement
def to_csv(result: SimResult, path: str | os.PathLike[str]) -> Path:
    """Write the log as CSV: a header row of the names of :data:`twmr.result.COLUMNS`
    (SI units, angles in rad), then one row per tick at full precision;
    returns the path."""
    p = user_path(path, "the CSV")
    cols = result.columns()
    table = np.column_stack(list(cols.values()))
    try:
        with p.open("w", encoding="utf-8", newline="") as f:
            f.write(",".join(cols) + "\n")
            np.savetxt(f, table, delimiter=",", fmt="%.17g")
    except OSError as e:
        raise ConfigError(f"{p}: cannot write the CSV: {e.strerror}") from None
    return p


@save_hook.implement
def save(result: SimResult, path: str | os.PathLike[str]) -> Path:
    """Save as a compressed ``.npz``: every array exactly, the scenario
    (as a scenario file, with the controller, its options and model), the
    metrics and the twmr version. :func:`load` reads it back."""
    p = user_path(path, "the result")
    model = result.controller_model
    meta = {
        "format": _FORMAT,
        "twmr_version": result.version,
        "fallen": result.fallen,
        "fall_time": result.fall_time,
        "status": result.status,
        "shaping": result.shaping,
        "f_limit": result.f_limit,
        "controller": result.controller,
        "controller_kind": result.controller_kind,
        "controller_options": result.controller_options,
        "controller_model": None
        if model is None
        else {**model.to_dict(), "allow_implausible": model.allow_implausible},
        "metrics": result.metrics(),
        "scenario": config.dumps(
            result.scenario,
            controller=result.controller_kind or None,
            options={result.controller_kind: result.controller_options}
            if result.controller_kind
            else None,
            model=model,
        ),
    }
    arrays = {name: getattr(result, name) for name in _ARRAYS}
    try:
        with p.open("wb") as f:
            np.savez_compressed(f, meta=np.array(json.dumps(meta)), **arrays)
    except OSError as e:
        raise ConfigError(f"{p}: cannot write the result: {e.strerror}") from None
    return p


@load_hook.implement
def load(cls: type[SimResult], path: str | os.PathLike[str]) -> SimResult:
    """Read a result written by :func:`save`.

    The file is treated as untrusted: its members, their declared sizes,
    dtypes and shapes and the stored metadata are checked before anything
    large is read, and at most :data:`MAX_LOAD_BYTES` are decompressed.

    Raises
    ------
    twmr.exceptions.ConfigError
        Not a file that :meth:`save` wrote, unreadable, corrupt, or too
        large; no other exception escapes for a bad file.
    """
    p = user_path(path, "the result")
    try:
        return _load(cls, p)
    except ConfigError:
        raise
    except Exception as e:
        # An untrusted file: whatever it makes the readers raise (zlib,
        # numpy's header parser, MemoryError, ...) is a bad file.
        raise ConfigError(f"{p}: not a valid twmr result ({type(e).__name__}: {e})") from None


def _load(cls: type[SimResult], p: Path) -> SimResult:
    def bad(why: str) -> ConfigError:
        return ConfigError(f"{p}: {why}")

    # A regular file only (a FIFO would block, /dev/zero never end).
    fileobj = open_regular(p, "the result")
    try:
        zf = zipfile.ZipFile(fileobj)
    except OSError as e:
        fileobj.close()
        raise bad(f"cannot read the result: {e.strerror or e}") from None
    except (zipfile.BadZipFile, ValueError):
        fileobj.close()
        raise bad("cannot read the result: not an npz file") from None
    with fileobj, zf:
        infos = {i.filename: i for i in zf.infolist()}
        names = {n[:-4] for n in infos if n.endswith(".npy")}
        if set(infos) != {n + ".npy" for n in names} or "meta" not in names:
            raise bad("not a twmr result (SimResult.save writes those)")
        total = sum(i.file_size for i in infos.values())
        if total > MAX_LOAD_BYTES or infos["meta.npy"].file_size > _MAX_META_BYTES:
            raise bad(
                f"the result would take {total:.3g} bytes, more than the limit of "
                f"{MAX_LOAD_BYTES:.3g} (twmr.result_io.MAX_LOAD_BYTES)"
            )

        def read(name: str) -> Any:
            try:
                with zf.open(name + ".npy") as f:
                    return np.lib.format.read_array(f, allow_pickle=False)
            except Exception as e:
                raise bad(f"member {name!r} is corrupt ({type(e).__name__}: {e})") from None

        meta_arr = read("meta")
        if meta_arr.shape != () or meta_arr.dtype.kind != "U":
            raise bad("not a twmr result (no metadata)")
        try:
            meta = json.loads(str(meta_arr))
        except (ValueError, RecursionError):
            raise bad("the stored metadata is not valid JSON") from None
        if not isinstance(meta, dict):
            raise bad("the stored metadata is not a table")
        fmt = meta.get("format")
        if fmt not in (1, _FORMAT):
            raise bad(f"result format {fmt!r}, expected {_FORMAT}")
        expected = set(_ARRAYS) | {"meta"}
        if fmt == 1:
            expected.discard("tau_command")
        if names != expected:
            raise bad(
                "not a twmr result: members "
                f"{', '.join(sorted(names ^ expected))} differ from SimResult.save's"
            )
        arrays: dict[str, Any] = {}
        n: int | None = None
        for name, cols in _SHAPES.items():
            if name not in names:
                continue
            a = read(name)
            if a.dtype != np.float64:
                raise bad(f"array {name!r} has dtype {a.dtype}, expected float64")
            if n is None:
                n = len(a) if a.ndim == 1 else -1
            want = (n,) if cols == 0 else (n, cols)
            if a.shape != want:
                raise bad(f"array {name!r} has shape {a.shape}, expected {want}")
            arrays[name] = a
        if n is None or n < 1:
            raise bad("the result has no ticks")
        if "tau_command" not in arrays:
            arrays["tau_command"] = np.full((n, 3), np.nan)

    def field(key: str, kinds: type | tuple[type, ...]) -> Any:
        if key not in meta or not isinstance(meta[key], kinds):
            raise bad(f"stored metadata `{key}` is missing or of the wrong type")
        return meta[key]

    field("fallen", bool)
    fall_time = meta.get("fall_time")
    if fall_time is not None and not isinstance(fall_time, (int, float)):
        raise bad("stored metadata `fall_time` is of the wrong type")
    status = field("status", dict)
    if not all(isinstance(k, str) and isinstance(v, bool) for k, v in status.items()):
        raise bad("stored metadata `status` is of the wrong type")
    shaping = meta.get("shaping")
    if shaping is not None and not (
        isinstance(shaping, dict) and all(isinstance(k, str) for k in shaping)
    ):
        raise bad("stored metadata `shaping` is of the wrong type")
    field("f_limit", (int, float))
    for key in ("controller", "controller_kind", "twmr_version", "scenario"):
        field(key, str)
    field("controller_options", dict)
    model = meta.get("controller_model")
    if model is not None and not isinstance(model, dict):
        raise bad("stored metadata `controller_model` is of the wrong type")
    # The stored scenario is untrusted text: it may name no file (a saved
    # result holds its command's samples inline), so loading reads nothing
    # but this file.
    stored = config.loads(meta["scenario"], source=f"{p} (stored scenario)", files=False)
    try:
        controller_model = None if model is None else RobotParams(**model)
    except TwmrError as e:
        raise bad(f"stored controller model: {e}") from None
    return cls(
        **arrays,
        fallen=bool(meta["fallen"]),
        fall_time=None if fall_time is None else float(fall_time),
        status=dict(status),
        shaping=None if shaping is None else dict(shaping),
        f_limit=float(meta["f_limit"]),
        scenario=stored.scenario,
        controller=meta["controller"],
        controller_kind=meta["controller_kind"],
        controller_options={k: _plain(v) for k, v in meta["controller_options"].items()},
        controller_model=controller_model,
        version=meta["twmr_version"],
    )

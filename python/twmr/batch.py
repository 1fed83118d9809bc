"""Many closed-loop runs: parameter sweeps on one core, all cores, or a cluster.

:func:`sweep` runs a grid or a random sample of points through a ``run``
function on any :class:`concurrent.futures.Executor`: local processes by
default, :class:`SerialExecutor` for debugging, or a Dask
``distributed.Client(...).get_executor()`` / Ray pool unchanged. Every run gets
its own seed, derived from the sweep's ``seed`` and the point's index only, so
the table does not depend on the executor, the worker count or the order in
which runs finish. With ``store=``, rows are written as they complete and a
rerun skips what is done.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import itertools
import math
import os
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from twmr import analysis, kinds, presets
from twmr._checks import count, number, open_regular, read_text, toml_loads, user_path
from twmr.events import Push
from twmr.exceptions import ConfigError, TwmrError
from twmr.params import RobotParams

_ROBOT_FIELDS = frozenset(f.name for f in dataclasses.fields(RobotParams)) - {
    "load_mass",
    "allow_implausible",
}

RunFn = Callable[[dict[str, Any], int], dict[str, Any]]

#: How often :func:`sweep` rewrites its store while runs complete (s).
FLUSH_SECONDS = 2.0

#: The most runs of one sweep (grid points or random samples): its points
#: are built, and its table held, before the first run.
MAX_RUNS = 1_000_000


@dataclasses.dataclass(frozen=True)
class Uniform:
    """A value drawn uniformly from ``[low, high]`` (random sweeps)."""

    low: float
    high: float

    def draw(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(self.low, self.high))


@dataclasses.dataclass(frozen=True)
class Choice:
    """A value drawn from ``values`` with equal probability (random sweeps)."""

    values: tuple[Any, ...]

    def draw(self, rng: np.random.Generator) -> Any:
        return self.values[int(rng.integers(len(self.values)))]


class SerialExecutor(concurrent.futures.Executor):
    """Runs each task at once in the calling process (for debugging and tests)."""

    def submit(
        self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any
    ) -> concurrent.futures.Future[Any]:
        f: concurrent.futures.Future[Any] = concurrent.futures.Future()
        try:
            f.set_result(fn(*args, **kwargs))
        except BaseException as e:  # noqa: BLE001  (the future carries it)
            f.set_exception(e)
        return f


def run_seed(seed: int, index: int) -> int:
    """The seed of run ``index`` of a sweep seeded with ``seed``."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


def points(
    space: Mapping[str, Any], *, samples: int | None = None, seed: int = 0
) -> list[dict[str, Any]]:
    """The points of a sweep: the grid (every value a sequence) or ``samples``
    random points (any value a :class:`Uniform` or :class:`Choice`; plain
    sequences are then sampled like a :class:`Choice`, scalars are fixed).

    Raises
    ------
    twmr.exceptions.ConfigError
        A random space without ``samples``, an empty axis, or more than
        :data:`MAX_RUNS` points (refused before any is built).
    """
    random = any(isinstance(v, (Uniform, Choice)) for v in space.values())
    if not random:
        sizes = {
            k: len(v) if isinstance(v, (list, tuple, range, np.ndarray)) else 1
            for k, v in space.items()
        }
        for k, n in sizes.items():
            if not n:
                raise ConfigError(f"sweep axis `{k}` is empty")
        total = math.prod(sizes.values())
        if total > MAX_RUNS:
            raise ConfigError(
                f"the sweep's grid has {total:.3g} points, more than the {MAX_RUNS} runs "
                "of one sweep (twmr.batch.MAX_RUNS): sample it (Uniform, Choice, `samples`)"
            )
        axes = {
            k: list(v) if isinstance(v, (list, tuple, range, np.ndarray)) else [v]
            for k, v in space.items()
        }
        keys = list(axes)
        return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*axes.values())]
    if samples is None:
        raise ConfigError("a random sweep (Uniform or Choice values) needs `samples` >= 1")
    try:
        samples = count("sweep", "samples", samples)
    except TwmrError as e:
        raise ConfigError(str(e)) from None
    if not 1 <= samples <= MAX_RUNS:
        raise ConfigError(
            f"sweep `samples` must be from 1 to {MAX_RUNS} (twmr.batch.MAX_RUNS), got {samples}"
        )
    out = []
    for i in range(samples):
        rng = np.random.default_rng(np.random.SeedSequence([seed, i, 1]))
        p = {}
        for k, v in space.items():
            if isinstance(v, (Uniform, Choice)):
                p[k] = v.draw(rng)
            elif isinstance(v, (list, tuple)):
                p[k] = Choice(tuple(v)).draw(rng)
            else:
                p[k] = v
        out.append(p)
    return out


def paper_run(point: dict[str, Any], seed: int) -> dict[str, Any]:
    """The default run of a sweep: the paper scenario (IV-B) with

    - ``load_mass`` (kg, default 3): the load, unknown to the controller;
    - ``model_error`` (default 0): every mass, length and inertia of the
      controller's model scaled by its own factor drawn from
      ``1 +- model_error`` with the run's seed;
    - ``push`` (N s, default 0) at ``push_time`` (s, default 8): a 0.1 s push;
    - ``hold`` (s, default 1): the hold before the command;
    - ``duration`` (s, default the paper's): the length of the run;
    - ``controller``: a kind of :data:`twmr.kinds.KINDS` (``"pfc"``, the
      default, ``"cascade"``, ``"lqr"``, ``"mpc"``);
    - any field of :class:`twmr.RobotParams` (``body_mass``, ...): the true
      robot's (``load_mass`` as above); the controller's model is the true
      robot, without its load and with the model error;

    any other key is passed to the controller as an option.

    Returns the run's :meth:`~twmr.SimResult.metrics` plus ``success`` (no fall
    and final error within 0.05 m).
    """
    p = dict(point)
    load = float(p.pop("load_mass", 3.0))
    err = float(p.pop("model_error", 0.0))
    push = float(p.pop("push", 0.0))
    push_time = float(p.pop("push_time", 8.0))
    hold = float(p.pop("hold", 1.0))
    duration = p.pop("duration", None)
    kind = p.pop("controller", "pfc")
    robot = {k: p.pop(k) for k in list(p) if k in _ROBOT_FIELDS}
    truth = RobotParams(**robot, load_mass=load)
    rng = np.random.default_rng(seed)
    errors = rng.uniform(-err, err, analysis.N_MODEL_ERRORS)
    model = analysis.perturbed_model(truth, errors)
    events = (Push(time=push_time, force=push / 0.1, duration=0.1),) if push else ()
    sc = presets.paper(hold=hold, load_mass=load).replace(params=truth, events=events)
    if duration is not None:
        sc = sc.replace(duration=float(duration))
    ctor = kinds.get(kind).cls
    # `twmr.simulate`, looked up when the run starts, so that a test or a
    # user may wrap it (the package's attribute, not a copy of it).
    import twmr

    r = twmr.simulate(sc, ctor(model, **p))
    m = r.metrics()
    m["success"] = float((not r.fallen) and m["final_position_error"] <= 0.05)
    return m


_PAPER_FIELDS = frozenset(
    {"load_mass", "model_error", "push", "push_time", "hold", "duration", "controller"}
)


def _check_paper_options(pts: list[dict[str, Any]]) -> None:
    """Before any run of :func:`paper_run`: every controller option of every
    point is an option of that point's kind (the same options go to every
    kind a sweep samples; one a kind does not have is an error naming it)."""
    seen: set[tuple[str, frozenset[str]]] = set()
    for p in pts:
        kind = p.get("controller", "pfc")
        opts = frozenset(k for k in p if k not in _PAPER_FIELDS and k not in _ROBOT_FIELDS)
        if (kind, opts) not in seen:
            seen.add((kind, opts))
            kinds.check_options(kinds.get(kind).name, dict.fromkeys(opts), "sweep: ")


def _task(run: RunFn, index: int, point: dict[str, Any], seed: int) -> dict[str, Any]:
    row = {"index": index, **point, "seed": seed}
    row.update(run(point, seed))
    return row


def check_store(path: str | os.PathLike[str]) -> Path:
    """``path`` as a sweep store, checked before any run starts: a ``.csv``
    (no extra needed) or a ``.parquet`` (needs pyarrow, ``pip install
    ".[sweep]"``); else a :class:`~twmr.exceptions.ConfigError` naming it."""
    p = Path(path)
    if p.suffix not in (".csv", ".parquet"):
        raise ConfigError(f"{p}: a sweep store is a .csv or a .parquet file")
    if p.suffix == ".parquet" and not _has_pyarrow():
        raise ConfigError(
            f"{p}: a .parquet store needs pyarrow, which the plain install does not bring "
            '(pip install ".[sweep]"); or give a .csv store'
        )
    return p


def _has_pyarrow() -> bool:
    try:
        import pyarrow  # type: ignore[import-untyped, import-not-found, unused-ignore]  # noqa: F401
    except ImportError:
        return False
    return True


def ignore_interrupts() -> None:
    """A worker process's initializer: leave Ctrl-C to the main process,
    which stops the sweep (and the workers) itself."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _stop(executor: concurrent.futures.Executor, futures: list[Any], own: bool) -> None:
    """Cancel what has not started; end an own process pool's workers now
    (a finished run is already in the rows, an unfinished one is rerun by
    the next sweep)."""
    for f in futures:
        f.cancel()
    if own:
        # The pool's worker processes and its manager thread, before
        # shutdown forgets them.
        procs = list((getattr(executor, "_processes", None) or {}).values())
        manager = getattr(executor, "_executor_manager_thread", None)
        executor.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            proc.terminate()
        for proc in procs:
            proc.join(1.0)
        # The manager thread sees its workers gone and closes its wakeup
        # pipe; left running, the interpreter's exit hook may write to that
        # pipe after it is closed ("Exception ignored ... Bad file
        # descriptor" on a loaded machine). Wait for it here.
        if manager is not None:
            manager.join(1.0)


def _read_store(path: Path) -> list[dict[str, Any]]:
    import pandas as pd

    if not path.exists():
        return []
    # A regular file only (pandas would block on a FIFO, read /dev/zero on).
    with open_regular(path, "the sweep's store") as f:
        df = pd.read_parquet(f) if path.suffix == ".parquet" else pd.read_csv(f)
    return df.to_dict("records")  # type: ignore[no-any-return]


def _write_store(path: Path, rows: list[dict[str, Any]]) -> None:
    import pandas as pd

    df = pd.DataFrame(sorted(rows, key=lambda r: r["index"]))
    tmp = path.with_name(path.name + ".tmp")
    if path.suffix == ".parquet":
        df.to_parquet(tmp, index=False)
    else:
        df.to_csv(tmp, index=False)
    os.replace(tmp, path)  # atomic: an interrupted write never loses rows


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return bool(a == b) or str(a) == str(b)


def sweep(
    space: Mapping[str, Any],
    *,
    run: RunFn = paper_run,
    samples: int | None = None,
    executor: concurrent.futures.Executor | None = None,
    seed: int = 0,
    store: str | os.PathLike[str] | None = None,
    progress: bool = True,
    workers: int | None = None,
) -> Any:
    """Run ``run(point, seed)`` over the points of ``space`` and return a
    pandas DataFrame with one row per point (``index``, the point's fields,
    ``seed`` and what ``run`` returned), sorted by index.

    Ctrl-C stops the sweep at once: the runs not started are cancelled (the
    default pool's workers ended), the finished ones are written to
    ``store``, and ``KeyboardInterrupt`` is raised.

    Parameters
    ----------
    space : mapping
        Field name to a sequence (grid), or to :class:`Uniform` /
        :class:`Choice` (random, with ``samples``).
    run : callable
        ``run(point, seed) -> dict``; must be picklable (a module-level
        function) for process or cluster executors. Default :func:`paper_run`.
    samples : int, optional
        Number of random points.
    executor : concurrent.futures.Executor, optional
        Where runs execute; default a local process pool with ``workers``
        workers (default one per core). A Dask ``Client.get_executor()``
        works unchanged.
    seed : int
        The sweep's seed; run ``i`` gets :func:`run_seed` ``(seed, i)``.
    store : path, optional
        A ``.csv`` or ``.parquet`` file written as runs complete (at most every
        :data:`FLUSH_SECONDS`, and at the end, also when interrupted); a rerun
        with the same space and seed skips the points already there.
    progress : bool
        Show a progress bar (tqdm) on stderr.
    workers : int, optional
        The size of the default process pool.

    Raises
    ------
    twmr.exceptions.ConfigError
        A malformed space, or a ``store`` written by a different sweep.
    ImportError
        pandas is not installed.
    """
    try:
        import pandas as pd
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("twmr.sweep returns a pandas DataFrame: pip install pandas") from e
    pts = points(space, samples=samples, seed=seed)
    if run is paper_run:
        _check_paper_options(pts)
    seeds = [run_seed(seed, i) for i in range(len(pts))]
    path = check_store(store) if store is not None else None
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)):
        raise ConfigError(f"`workers` must be a whole number, got {workers!r}")
    if workers is not None and workers < 1:
        raise ConfigError(f"`workers` must be at least 1, got {workers}")
    done: dict[int, dict[str, Any]] = {}
    if path is not None:
        for row in _read_store(path):
            i = int(row["index"])
            if (
                i >= len(pts)
                or int(row["seed"]) != seeds[i]
                or not all(_same(row.get(k), v) for k, v in pts[i].items())
            ):
                raise ConfigError(
                    f"{path}: row {i} belongs to a different sweep (space or seed changed)"
                )
            done[i] = row
    todo = [i for i in range(len(pts)) if i not in done]
    rows = list(done.values())
    own = executor is None
    ex = executor or concurrent.futures.ProcessPoolExecutor(
        max_workers=workers or os.cpu_count() or 1, initializer=ignore_interrupts
    )
    bar = _progress(len(pts), len(done), progress)
    last_flush, written = time.monotonic(), len(rows)
    futures: list[Any] = []
    try:
        for i in todo:
            futures.append(ex.submit(_task, run, i, pts[i], seeds[i]))
        for f in concurrent.futures.as_completed(futures):
            rows.append(f.result())
            bar(1)
            # Rewriting the store is O(rows): do it at most every FLUSH_SECONDS,
            # so an interruption loses at most that much work.
            if path is not None and time.monotonic() - last_flush >= FLUSH_SECONDS:
                _write_store(path, rows)
                last_flush, written = time.monotonic(), len(rows)
    except BaseException:
        # Ctrl-C (or a failed run): stop at once, keep what finished.
        _stop(ex, futures, own)
        own = False
        raise
    finally:
        bar(None)
        if path is not None and len(rows) > written:
            _write_store(path, rows)
        if own:
            ex.shutdown(cancel_futures=True)
    return pd.DataFrame(sorted(rows, key=lambda r: r["index"])).reset_index(drop=True)


def _progress(total: int, initial: int, enabled: bool) -> Callable[[int | None], None]:
    if not enabled:
        return lambda _: None
    try:
        from tqdm import tqdm
    except ImportError:
        return lambda _: None
    bar = tqdm(total=total, initial=initial, desc="twmr sweep", unit="run")

    def update(n: int | None) -> None:
        if n is None:
            bar.close()
        else:
            bar.update(n)

    return update


def load_sweep(source: str | os.PathLike[str]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Read a sweep file: ``(space, options)`` for :func:`sweep`.

    The file has a ``[space]`` table (each field a list for a grid, or
    ``{uniform = [low, high]}`` / ``{choice = [...]}`` for random sampling, or a
    plain value held fixed) and an optional ``[sweep]`` table with
    ``samples``, ``seed``, ``store`` (relative to the file), ``x``, ``y`` (the
    axes of the success plot). See ``examples/sweep.toml``.

    Raises
    ------
    twmr.exceptions.ConfigError
        Unreadable file, TOML syntax, or a malformed entry (named).
    """
    path = user_path(source, "the sweep file")
    data = toml_loads(read_text(path, "the sweep file"), str(path))
    unknown = set(data) - {"space", "sweep", "robot"}
    if unknown:
        raise ConfigError(
            f"{path}: unknown table(s) {sorted(unknown)} (expected [space], [sweep], [robot])"
        )
    if not isinstance(data.get("space"), dict) or not data["space"]:
        raise ConfigError(f"{path}: a [space] table with at least one field is required")
    space: dict[str, Any] = {}
    for k, v in data["space"].items():
        if isinstance(v, dict):
            if set(v) == {"uniform"} and isinstance(v["uniform"], list) and len(v["uniform"]) == 2:
                try:
                    low, high = (number(f"space.{k}", "uniform", x) for x in v["uniform"])
                except TwmrError as e:
                    raise ConfigError(f"{path}: {e}") from None
                space[k] = Uniform(low, high)
            elif set(v) == {"choice"} and isinstance(v["choice"], list) and v["choice"]:
                space[k] = Choice(tuple(v["choice"]))
            else:
                raise ConfigError(
                    f"{path}: space.{k}: expected a list, a value, {{uniform = [low, high]}} "
                    "or {choice = [...]}"
                )
        else:
            space[k] = v
    # [robot]: the true robot's fields, held fixed over the sweep (a field in
    # [space] as well varies instead).
    robot = data.get("robot", {})
    if not isinstance(robot, dict):
        raise ConfigError(f"{path}: robot: expected a table of RobotParams fields")
    for k, v in robot.items():
        if k not in _ROBOT_FIELDS and k != "load_mass":
            raise ConfigError(f"{path}: robot.{k}: not a field of twmr.RobotParams")
        try:
            RobotParams(**{k: v})
        except TwmrError as e:
            raise ConfigError(f"{path}: robot.{k}: {e}") from None
        space.setdefault(k, v)
    opts = dict(data.get("sweep", {}))
    known = {"samples", "seed", "store", "x", "y"}
    if set(opts) - known:
        raise ConfigError(
            f"{path}: sweep: unknown key(s) {sorted(set(opts) - known)} ({sorted(known)})"
        )
    for key in ("samples", "seed"):
        if key in opts:
            try:
                count(
                    "", f"sweep.{key}", opts[key], maximum=MAX_RUNS if key == "samples" else 2**63
                )
            except TwmrError as e:
                raise ConfigError(f"{path}: {e}") from None
    for key in ("store", "x", "y"):
        if key in opts and not isinstance(opts[key], str):
            raise ConfigError(f"{path}: sweep.{key}: expected a string")
    if "store" in opts:
        opts["store"] = str(path.parent / opts["store"])
    return space, opts


def plot_success(df: Any, *, x: str = "load_mass", y: str = "model_error", ax: Any = None) -> Any:
    """The success region of a sweep: each run a dot at ``(x, y)``, green where
    it tracked (no fall, final error within 0.05 m), red where it did not,
    with the success rate in the title. Returns the axes."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(7, 5))
    ok = df["success"] > 0.5
    size = max(2.0, min(30.0, 8000.0 / max(len(df), 1)))
    # Failures on top: they are the few points worth seeing.
    ax.scatter(df.loc[ok, x], df.loc[ok, y], s=size, c="tab:green", label="tracked", alpha=0.4)
    ax.scatter(df.loc[~ok, x], df.loc[~ok, y], s=2 * size, c="tab:red", label="failed", alpha=0.9)
    from twmr.plotting import sweep_label

    ax.set(
        xlabel=sweep_label(x),
        ylabel=sweep_label(y),
        title=f"success {100 * ok.mean():.1f} % of {len(df)} runs",
    )
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)
    return ax

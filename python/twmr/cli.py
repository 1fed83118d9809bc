"""The ``twmr`` command.

``twmr params [--toml] [--params FILE]``
    Print the robot parameters (the reference robot by default) as a table with
    the paper's symbols, or as TOML.
``twmr equilibrium [--load-mass KG] [--arm-angle DEG] [--params FILE]``
    Print the balanced posture, the holding torques and the open-loop poles of
    the linearization about it.
``twmr reproduce [--out DIR] [--quiet]``
    Run the paper's experiments and the variants of the reproduction report;
    write the figures (Fig. 7-10 and the PFC as printed), ``metrics.csv`` and
    ``summary.md`` into DIR (default ``results``).
``twmr simulate SCENARIO.toml [--controller KIND] [--set KEY=VALUE ...] [--plot PNG]
[--signals ...] [--csv CSV] [--npz NPZ] [--log LOG] [--quiet]``
    Run a scenario file (see :mod:`twmr.config` and ``examples/``), print its
    metrics, and write a figure, the log as CSV, or the whole result as npz
    (:meth:`twmr.SimResult.load` reads it back). ``--set`` changes one option
    of the controller (``--set t_clrt=0.6``) over the file's.

``twmr sweep SWEEP.toml [--samples N] [--store FILE] [--plot PNG] [--workers N] [--quiet]``
    Run a sweep file (``[space]``, ``[sweep]``; see :func:`twmr.batch.load_sweep`
    and ``examples/sweep.toml``) on local processes, writing results to its
    store as they complete (a rerun resumes), then print the success rate and
    plot the success region.

``twmr replay LOG --controller KIND``, ``twmr identify LOG --out robot.toml``,
``twmr calibrate LOG``, ``twmr experiment SCENARIO.toml``, ``twmr design robot.toml``
    Robot logs: replay, parameter identification, the effective wheel
    radius, an experiment's information before recording, a PFC design for
    the identified robot (see :mod:`twmr._cli_logs` and
    ``docs/identification.md``).

``twmr animate RESULT.npz [RESULT.npz ...] --out run.gif|run.mp4 [--fps F] [--speed S]
[--max-frames N]``
    Animate saved results side by side (:func:`twmr.animation.animate`).

``twmr --version`` prints the version.
``--signals`` without ``--plot`` is a usage mistake (it would draw nothing).

User mistakes (a bad file, an out-of-range value, a bad argument, a missing
optional dependency) print one line on stderr and exit with status 2, without
a traceback; Ctrl-C exits with 130, and a closed pipe (``twmr params | head``)
quietly with 141.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from twmr import kinds
from twmr.exceptions import ConfigError, TwmrError
from twmr.params import RobotParams
from twmr.plant import Plant
from twmr.sim import simulate


def _load(path: str | None) -> RobotParams:
    # Always a file name here (RobotParams.from_toml would take a str with an
    # `=` in it for TOML text).
    return RobotParams() if path is None else RobotParams.from_toml(Path(path))


def _params(args: argparse.Namespace) -> None:
    p = _load(args.params)
    if args.toml:
        sys.stdout.write(p.to_toml())
        return
    values = p.to_dict()
    print(f"{'name':<28} {'symbol':<12} {'value':<24} unit")
    for name, symbol, unit in RobotParams.symbols():
        v = values[name]
        shown = ", ".join(f"{x:g}" for x in v) if isinstance(v, tuple) else f"{v:g}"
        print(f"{name:<28} {symbol:<12} {shown:<24} {unit}")


def _equilibrium(args: argparse.Namespace) -> None:
    params = _load(args.params)
    if args.load_mass is not None:
        # The robot carrying that load: its a1, b1 and poles, not only its posture.
        try:
            params = params.replace(load_mass=args.load_mass)
        except TwmrError as e:
            raise type(e)(f"--load-mass: {e}") from None
    plant = Plant(params)
    x0, tau0 = plant.equilibrium(arm_angle=math.radians(args.arm_angle))
    a, _ = plant.linearize(x0, tau0)
    poles = np.linalg.eigvals(a)
    load = plant.params.load_mass
    print(f"load mass            {load:g} kg, arm at {args.arm_angle:g} deg from vertical")
    print(f"pitch theta_p        {math.degrees(x0[2]):.3f} deg")
    print(f"arm angle theta_a    {math.degrees(x0[3]):.3f} deg (relative to the body)")
    print(f"holding torque tau_a {tau0[2]:.4f} N m (motor side); wheels 0 N m")
    print(f"a1, b1               {plant.a1:.4f} N m, {plant.b1(x0[2], x0[3]):.4f} N m")
    shown = ", ".join(f"{z.real:+.3f}{z.imag:+.3f}j" for z in sorted(poles, key=lambda z: -z.real))
    print(f"open-loop poles      {shown} (1/s)")


def _say(args: argparse.Namespace, message: str) -> None:
    if not args.quiet:
        print(message, file=sys.stderr)


def _progress(args: argparse.Namespace, total: int, what: str) -> Any:
    """A tqdm progress bar on stderr (a no-op with --quiet)."""
    from tqdm import tqdm  # type: ignore[import-untyped, unused-ignore]

    return tqdm(
        total=total, desc=what, unit="run", disable=args.quiet, file=sys.stderr, leave=False
    )


def _writable_dir(path: str, what: str) -> Path:
    """``path`` as a folder that exists (made if need be) and can be written,
    checked before any work starts; else a one-line error naming it."""
    import tempfile

    p = Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=p):
            pass
    except OSError as e:
        why = "it is a file" if p.is_file() else (e.strerror or str(e))
        raise ConfigError(f"{p}: cannot write the {what} there: {why}") from None
    return p


def _reproduce(args: argparse.Namespace) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from twmr import reproduce

    _writable_dir(args.out, "figures and tables")
    with _progress(args, len(reproduce.EXPERIMENTS), "twmr reproduce: simulating") as bar:
        results = reproduce.run(progress=lambda key: bar.update())
    _say(args, f"twmr reproduce: writing figures and tables to {args.out}/ ...")
    try:
        paths = reproduce.write(args.out, results)
    except OSError as e:
        raise ConfigError(f"cannot write to {args.out}: {e.strerror}") from None
    for p in paths:
        print(p)
    m = results["pfc"].metrics()
    _say(
        args,
        f"PFC: RMS error {m['rms_position_error']:.4f} m, final {m['final_position_error']:.4f} m; "
        f"cascade: RMS {results['cascade'].metrics()['rms_position_error']:.3f} m",
    )


_METRICS = [
    ("rms_position_error", "RMS position error", "m", ".4f"),
    ("max_position_error", "max position error", "m", ".4f"),
    ("final_position_error", "final position error", "m", ".4f"),
    ("pitch_min_deg", "pitch min", "deg", ".2f"),
    ("pitch_max_deg", "pitch max", "deg", ".2f"),
    ("max_abs_wheel_torque", "max wheel torque", "N m", ".3f"),
    ("saturation_fraction", "f_d saturated", "of ticks", ".3f"),
]


def _written(path: str, what: str) -> Path:
    p = Path(path)
    if p.parent != Path() and not p.parent.is_dir():
        raise ConfigError(f"{p}: cannot write the {what}: folder {p.parent} does not exist")
    return p


_DEFAULT_SIGNALS = "position,pitch,force"


def _shaping_line(s: dict[str, Any]) -> str:
    """One line on what command shaping did (``SimResult.shaping``)."""
    why = {
        "step": "a step (infinite acceleration)",
        "acceleration": f"acceleration {s['peak_accel']:.3g} m/s^2",
        "speed": f"speed {s['peak_speed']:.3g} m/s",
        "speed_jump": "velocity jumps between samples",
    }.get(s["reason"], s["reason"])
    limits = f"limits {s['accel_limit']:.3g} m/s^2, {s['speed_limit']:.3g} m/s"
    if not s["applied"]:
        return f"no (shaping off): {why} beyond the {limits}"
    return f"{why} beyond the {limits}; arrives {s['delay']:.2f} s later"


def _option_value(text: str) -> Any:
    """A ``--set`` value as in a scenario file: TOML (``0.6``, ``true``,
    ``[1.0, 0.1]``, ``"paper"``), or else the text itself (``paper``)."""
    import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _controller(spec: Any, kind: str, sets: list[str]) -> Any:
    """The file's controller of ``kind``, with the ``--set KEY=VALUE``
    options over the file's; a bad one is named (``--set key=value: ...``,
    with the option the name is closest to)."""
    given: dict[str, tuple[str, Any]] = {}
    for item in sets:
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise ConfigError(f"--set {item}: expected KEY=VALUE (an option of the {kind} kind)")
        given[key.strip()] = (item, _option_value(value.strip()))
    if not given:
        return spec.make_controller(kind)
    cls = kinds.get(kind).cls
    base = dict(spec.options.get(kind, {}))
    options = {**base, **{k: v for k, (_, v) in given.items()}}
    try:
        return cls(spec.model, **options)
    except TwmrError as whole:
        # Blame the first --set that fails alone over the file's options.
        for key, (item, value) in given.items():
            try:
                cls(spec.model, **{**base, key: value})
            except TwmrError as e:
                raise type(e)(f"--set {item}: {e}") from None
        raise type(whole)(f"--set: {whole}") from None


def _simulate(args: argparse.Namespace) -> None:
    from twmr import config

    outputs = {
        "plot": args.plot and _written(args.plot, "figure"),
        "csv": args.csv and _written(args.csv, "CSV"),
        "npz": args.npz and _written(args.npz, "result"),
    }
    signals = [s.strip() for s in (args.signals or _DEFAULT_SIGNALS).split(",") if s.strip()]
    from twmr import plotting

    for s in signals:
        if s not in plotting.SIGNALS:
            raise ConfigError(
                f"--signals: unknown signal {s!r}: expected one of {', '.join(plotting.SIGNALS)}"
            )
    if args.signals is not None and not args.plot:
        raise ConfigError("--signals chooses what --plot draws: give --plot PNG too")
    if args.log and Path(args.log).suffix == ".parquet":
        try:
            import pyarrow  # type: ignore[import-untyped, import-not-found, unused-ignore]  # noqa: F401
        except ImportError:
            # Before the run, not after it.
            raise ConfigError(
                f"--log {args.log}: a Parquet log needs pyarrow, which the plain install "
                'does not bring (pip install ".[sweep]"); or give a .csv log'
            ) from None
    spec = config.load(args.scenario)
    kind = args.controller or spec.controller
    controller = _controller(spec, kind, args.set or [])
    _say(args, f"twmr simulate: {spec.scenario.name}, {controller!r}, {spec.scenario.duration:g} s")
    try:
        result = simulate(spec.scenario, controller)
    except TwmrError as e:
        # Name the file, as the errors found while reading it do.
        raise type(e)(f"{args.scenario}: {e}") from None
    m = result.metrics()
    print(f"{'scenario':<22} {spec.scenario.name}")
    print(f"{'controller':<22} {result.controller}")
    for key, label, unit, fmt in _METRICS:
        print(f"{label:<22} {m[key]:{fmt}} {unit}")
    print(f"{'fell at':<22} {'-' if not result.fallen else f'{result.fall_time:.3f} s'}")
    shaping = result.shaping or {}
    if shaping.get("reason", "feasible") != "feasible":
        print(f"{'command shaped':<22} {_shaping_line(shaping)}")
    if not result.status.get("ok", True):
        bad = ", ".join(k for k, v in result.status.items() if v and k != "ok")
        print(f"{'controller faults':<22} {bad}")
    if outputs["csv"]:
        print(result.to_csv(outputs["csv"]))
    if outputs["npz"]:
        print(result.save(outputs["npz"]))
    if args.log:  # a robot log (docs/log_format.md), for twmr replay / identify
        print(result.to_log(_written(args.log, "log")))
    if outputs["plot"]:
        import matplotlib

        matplotlib.use("Agg")
        fig = result.plot(signals=signals)
        try:
            plotting.save(fig, outputs["plot"])
        except OSError as e:
            raise ConfigError(f"{outputs['plot']}: cannot write the figure: {e.strerror}") from None
        except ValueError as e:  # e.g. an unknown image format
            raise ConfigError(f"{outputs['plot']}: cannot write the figure: {e}") from None
        print(outputs["plot"])


def _sweep(args: argparse.Namespace) -> None:
    from twmr import batch

    space, opts = batch.load_sweep(args.sweep)
    samples = args.samples if args.samples is not None else opts.get("samples")
    store = args.store or opts.get("store")
    plot = args.plot and _written(args.plot, "figure")
    if store:
        # The store's format is checked before any run starts, and named by
        # where it was given.
        where = "--store" if args.store else f"{args.sweep}: sweep.store"
        try:
            batch.check_store(store)
        except ConfigError as e:
            raise ConfigError(f"{where}: {e}") from None
        _written(store, "store")
    if args.workers is not None:
        # As the simulator's `threads`: a few per core at most (each is a process).
        from twmr._rust import core as _core

        most = _core.max_threads()
        if not 1 <= args.workers <= most:
            raise ConfigError(
                f"--workers: expected 1 to {most} ({_core.MAX_THREADS_PER_CORE} per core), "
                f"got {args.workers}"
            )
    n = len(batch.points(space, samples=samples, seed=opts.get("seed", 0)))
    _say(args, f"twmr sweep: {n} runs of {args.sweep}" + (f", results in {store}" if store else ""))
    try:
        df = batch.sweep(
            space,
            samples=samples,
            seed=opts.get("seed", 0),
            store=store,
            progress=not args.quiet,
            workers=args.workers,
        )
    except KeyboardInterrupt:
        if store:
            _say(args, f"twmr sweep: the finished runs are in {store}; a rerun resumes")
        raise
    ok = df["success"].mean() if "success" in df else float("nan")
    print(f"{'runs':<22} {len(df)}")
    print(f"{'tracked':<22} {100 * ok:.1f} % (no fall, final error <= 0.05 m)")
    if "fallen" in df:
        print(f"{'fell':<22} {100 * df['fallen'].mean():.1f} %")
    if store:
        print(store)
    if plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        x, y = opts.get("x", "load_mass"), opts.get("y", "model_error")
        for axis in (x, y):
            if axis not in df:
                raise ConfigError(f"{args.sweep}: sweep.x/y: `{axis}` is not a field of the sweep")
        ax = batch.plot_success(df, x=x, y=y)
        ax.figure.savefig(plot, dpi=110, bbox_inches="tight")
        plt.close(ax.figure)
        print(plot)


def _animate(args: argparse.Namespace) -> None:
    from twmr import animation
    from twmr.result import SimResult

    out = _written(args.out, "animation")
    results = [SimResult.load(p) for p in args.results]
    _say(args, f"twmr animate: {len(results)} run(s) to {out} ...")
    written = animation.animate(
        results,
        out,
        fps=args.fps,
        speed=args.speed,
        max_frames=args.max_frames,
        progress=not args.quiet,
    )
    print(written)


class _Parser(argparse.ArgumentParser):
    """Usage mistakes are one line (and exit status 2), like the others."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``twmr`` console script; returns the exit status."""
    parser = _Parser(prog="twmr", description=__doc__.split("\n")[0])
    from twmr import __version__

    parser.add_argument("--version", action="version", version=f"twmr {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("params", help="print the robot parameters")
    p.add_argument("--toml", action="store_true", help="print TOML instead of a table")
    p.add_argument("--params", metavar="FILE", help="robot parameters (TOML)")
    p.set_defaults(run=_params)
    e = sub.add_parser("equilibrium", help="balanced posture and open-loop poles")
    e.add_argument("--load-mass", type=float, default=None, metavar="KG")
    e.add_argument("--arm-angle", type=float, default=90.0, metavar="DEG")
    e.add_argument("--params", metavar="FILE", help="robot parameters (TOML)")
    e.set_defaults(run=_equilibrium)
    r = sub.add_parser("reproduce", help="run the paper's experiments, write figures and tables")
    r.add_argument("--out", default="results", metavar="DIR", help="output folder (results)")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress messages")
    r.set_defaults(run=_reproduce)
    s = sub.add_parser("simulate", help="run a scenario file (TOML)")
    s.add_argument("scenario", metavar="SCENARIO.toml", help="the scenario file")
    s.add_argument(
        "--controller", choices=kinds.NAMES, help="controller (default: the file's, or pfc)"
    )
    s.add_argument("--plot", metavar="PNG", help="write a figure of the run")
    s.add_argument(
        "--signals",
        default=None,
        metavar="LIST",
        help="signals to plot with --plot, comma separated (default position,pitch,force; "
        "also error, velocity, arm, yaw, torque, arm_torque, load)",
    )
    s.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="a controller option over the file's, as in its [pfc] (or [cascade], [lqr], "
        "[mpc]) table; repeatable: --set t_clrt=0.6 --set preset=offset_free",
    )
    s.add_argument("--csv", metavar="CSV", help="write the log as CSV")
    s.add_argument("--npz", metavar="NPZ", help="write the result (SimResult.save)")
    s.add_argument("--log", metavar="LOG", help="write a robot log (CSV or .parquet)")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress messages")
    s.set_defaults(run=_simulate)
    w = sub.add_parser("sweep", help="run a sweep file (TOML) on local processes")
    w.add_argument("sweep", metavar="SWEEP.toml")
    w.add_argument("--samples", type=int, metavar="N", help="override [sweep] samples")
    w.add_argument("--store", metavar="FILE", help="override [sweep] store (.csv, .parquet)")
    w.add_argument("--plot", metavar="PNG", help="success region figure")
    w.add_argument("--workers", type=int, metavar="N", help="worker processes (default: cores)")
    w.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    w.set_defaults(run=_sweep)
    from twmr import _cli_logs  # replay, identify, design (robot logs)

    _cli_logs.add_parsers(sub)
    a = sub.add_parser("animate", help="a GIF or MP4 of saved results (side by side)")
    a.add_argument("results", nargs="+", metavar="RESULT.npz", help="from --npz or SimResult.save")
    a.add_argument("--out", required=True, metavar="FILE", help="run.gif (Pillow) or run.mp4")
    a.add_argument("--fps", type=int, default=20, help="frames per second (20)")
    a.add_argument("--speed", type=float, default=1.0, help="playback speed (1: real time)")
    a.add_argument("--max-frames", type=int, default=400, metavar="N", help="at most N (400)")
    a.add_argument("-q", "--quiet", action="store_true", help="no progress messages")
    a.set_defaults(run=_animate)
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help (0) or a usage mistake (2, already printed)
        return e.code if isinstance(e.code, int) else 2
    try:
        args.run(args)
        sys.stdout.flush()
    except TwmrError as err:
        print(f"twmr {args.command}: error: {err}", file=sys.stderr)
        return 2
    except ImportError as err:
        # An optional dependency the command needs (pyarrow for Parquet,
        # mujoco, ffmpeg's writer): the message says what to install.
        print(f"twmr {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"twmr {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (`twmr params | head`): not an error of ours.
        # Point stdout at /dev/null so that the interpreter's final flush
        # does not fail again.
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    return 0


if __name__ == "__main__":
    sys.exit(main())

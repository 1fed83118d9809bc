"""The log subcommands of the ``twmr`` command: ``replay``, ``identify``,
``calibrate``, ``experiment``, ``design``.

``twmr replay LOG --controller KIND [--model FILE] [--scenario FILE] [--set K=V ...] [--csv OUT]``
    Feed a log's measurements through a fresh controller and print how its
    torques compare with the logged ones (``bit-identical`` for a log twmr
    wrote of the same controller). Options and model: the log's own (twmr
    logs record them) unless ``--scenario`` (its ``[model]`` and
    ``[KIND]`` tables) or ``--model`` is given; ``--set`` overrides single
    options (TOML values: ``--set n_h=3 --set preview=false``).
``twmr identify LOG [--out robot.toml] [--prior FILE] [--window S] [--pitch-from angle|gyro]
[--wheel-radius M] [--report FILE]``
    Identify the robot (the physical robot nearest the log and the prior),
    print its base parameters with their standard errors, one line per
    warning, write a RobotParams file and the details (``--report``).
``twmr calibrate LOG [--end-distance M] [--column ref_d] [--nominal M]``
    The effective wheel radius from an external position reference.
``twmr experiment SCENARIO.toml [--prior FILE]``
    Before recording: simulate the robot expected on the scenario and say
    what a log of it would identify (each parameter group's condition
    number, the saturation, whether identify would warn).
``twmr design ROBOT.toml [--load-mass KG] [--objective offset|speed] [--b3-error F]
[--allow-implausible]``
    Print the recommended PFC design for that robot as a ``[pfc]`` table for
    a scenario file, with its margins.
"""

from __future__ import annotations

import argparse
import json
import math
import tomllib
import warnings
from pathlib import Path
from typing import Any

from twmr import kinds
from twmr._checks import check_toml
from twmr.exceptions import ConfigError, TwmrError
from twmr.params import RobotParams


def _controller(kind: str, model: RobotParams | None, options: dict[str, Any]) -> Any:
    return kinds.get(kind).cls(model, **options)


def _set_options(pairs: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set: expected KEY=VALUE, got {pair!r}")
        text = f"v = {value.strip()}"
        check_toml(text, f"--set {key.strip()}")
        try:
            out[key.strip()] = tomllib.loads(text)["v"]
        except tomllib.TOMLDecodeError:
            out[key.strip()] = value.strip()  # a bare string such as paper_45
    return out


def _replay(args: argparse.Namespace) -> None:
    from twmr.log import read_log
    from twmr.replay import replay

    lg = read_log(args.log)
    # The metadata's types are checked by read_log.
    meta = lg.meta.get("controller") or {}
    model: RobotParams | None = None
    options: dict[str, Any] = {}
    if meta.get("kind") == args.controller:
        options = dict(meta.get("options") or {})
        if meta.get("model") is not None:
            try:
                model = RobotParams(**meta["model"])
            except TwmrError as e:
                raise ConfigError(
                    f"{args.log}: the log's metadata `controller.model`: {e}"
                ) from None
    if args.scenario:
        from twmr import config

        spec = config.load(args.scenario)
        model = spec.model
        options = spec.controller_options(args.controller)
    if args.model:
        model = RobotParams.from_toml(Path(args.model))
    options.update(_set_options(args.set or []))
    result = replay(lg, _controller(args.controller, model, options))
    print(f"{'log':<22} {args.log} ({len(lg)} rows, {lg.t[-1] - lg.t[0]:g} s)")
    print(f"{'controller':<22} {result.controller}")
    if result.identical():
        print(f"{'torques':<22} bit-identical to the log")
    else:
        mx, rms = result.max_abs_difference(), result.rms_difference()
        for i, n in enumerate(("tau_r", "tau_l", "tau_a")):
            print(f"{n + ' difference':<22} max {mx[i]:.4g} N m, RMS {rms[i]:.4g} N m")
    if args.csv:
        print(result.to_csv(args.csv))


def _prior(path: str | None) -> Any:
    from twmr.identification import Prior

    return None if path is None else Prior.from_toml(Path(path))


def _identify(args: argparse.Namespace) -> None:
    from twmr.identification import BASE_DOC, IdentificationWarning, identify
    from twmr.log import read_log

    lg = read_log(args.log)
    report = args.report and _written_file(args.report, "report")
    out = args.out and _written_file(args.out, "robot")
    options: dict[str, Any] = {}
    if args.window is not None:
        options["window"] = args.window
    if args.wheel_radius is not None:
        options["wheel_radius"] = args.wheel_radius
    with warnings.catch_warnings():
        # The warnings are printed below, one line each.
        warnings.simplefilter("ignore", IdentificationWarning)
        ident = identify(lg, prior=_prior(args.prior), pitch_from=args.pitch_from, **options)
    true = lg.robot() if args.compare else None
    head = f"{'base parameter':<16} {'estimate':>12} {'std error':>10} {'from':>6}"
    if true is not None:
        head += f" {'true':>12} {'error':>8}"
    print(head + "  unit")
    for row in ident.table(true):
        src = "log" if row["identified"] else "prior"
        line = f"{row['name']:<16} {row['value']:12.6g} {row['stderr']:10.2g} {src:>6}"
        if true is not None:
            err = row["error"]
            line += f" {row['true']:12.6g} " + (
                f"{100 * err:7.2f}%" if math.isfinite(err) else f"{'-':>8}"
            )
        print(line + f"  {BASE_DOC[row['name']][1]}")
    print(f"{'samples':<16} {ident.samples} (condition number {ident.condition_number:.3g})")
    print(
        f"{'groups':<16} "
        + ", ".join(f"{g} {c:.3g}" for g, c in ident.group_condition.items())
        + " (condition numbers)"
    )
    print(
        f"{'residual RMS':<16} "
        + ", ".join(f"{v:.3g}" for v in ident.residual_rms)
        + " (d: N; yaw, pitch, arm: N m)"
    )
    if ident.wheel_radius is not None:
        print(f"{'wheel radius':<16} {ident.wheel_radius}")
    print(f"{'from the prior':<16} {', '.join(ident.not_identifiable) or '-'}")
    for line in ident.warnings:
        print(f"warning: {line}")
    if report:
        text = (
            json.dumps(ident.to_dict(), indent=1)
            if report.suffix == ".json"
            else f"<!-- twmr identify {args.log} -->\n" + ident.report()
        )
        _write(report, text, "report")
        print(report)
    elif ident.warnings:
        print("(the details: --report FILE)")
    if out:
        _write(
            out, f"# identified by twmr identify from {args.log}\n" + ident.robot.to_toml(), "robot"
        )
        print(out)


def _written_file(path: str, what: str) -> Path:
    p = Path(path)
    if p.parent != Path() and not p.parent.is_dir():
        raise ConfigError(f"{p}: cannot write the {what}: folder {p.parent} does not exist")
    return p


def _write(path: Path, text: str, what: str) -> None:
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as e:
        raise ConfigError(f"{path}: cannot write the {what}: {e.strerror}") from None


def _calibrate(args: argparse.Namespace) -> None:
    from twmr.identification import calibrate_wheel_radius
    from twmr.log import read_log

    lg = read_log(args.log)
    cal = calibrate_wheel_radius(
        lg, nominal=args.nominal, end_distance=args.end_distance, column=args.column
    )
    print(f"{'effective radius':<18} {cal.radius:.6g} m (+- {cal.stderr:.2g} m)")
    print(f"{'nominal radius':<18} {cal.nominal:.6g} m ({100 * (cal.ratio - 1):+.3f} %)")
    print(f"{'from':<18} the {cal.source} ({cal.rows} rows)")
    print(f"# twmr identify LOG --wheel-radius {cal.radius:.6g}, or in a prior: wheel_radius")


def _experiment(args: argparse.Namespace) -> None:
    from twmr import config
    from twmr.identification import experiment_information

    spec = config.load(args.scenario)
    prior = _prior(args.prior)
    # The file's controller with its options; with a prior, believing the
    # prior's robot (without its load).
    controller = spec.make_controller(spec.controller)
    if prior is not None:
        model = prior.robot.replace(load_mass=0.0, allow_implausible=True)
        controller = _controller(spec.controller, model, spec.controller_options())
    info = experiment_information(spec.scenario, prior=prior, controller=controller)
    who = "the prior's robot" if prior is not None else "the file's robot"
    print(f"# {args.scenario}: {who}, {info.identification.samples} regression rows")
    print(info.summary())


def _design(args: argparse.Namespace) -> None:
    from twmr.analysis import recommend_design

    robot = RobotParams.from_toml(Path(args.robot), allow_implausible=args.allow_implausible)
    d = recommend_design(
        robot, load_mass=args.load_mass, objective=args.objective, b3_error=args.b3_error
    )
    o = d["options"]
    load = robot.load_mass if args.load_mass is None else args.load_mass
    print(f"# PFC for {args.robot} (load {load:g} kg): twmr.analysis.recommend_design,")
    print(f"# objective {args.objective!r}, B3 errors within +-{100 * args.b3_error:g} %.")
    print(f'# Paste into a scenario file; the controller\'s robot: [model] file = "{args.robot}"')
    print("[pfc]")
    print(f"n_h = {o['n_h']}")
    print(f"n_b = {o['n_b']}")
    print(f"t_clrt = {o['t_clrt']:g}")
    print(f"output_weights = [{', '.join(f'{w:g}' for w in o['output_weights'])}]")
    print(f"b3_scale = {o['b3_scale']:g}")
    print("# margins:")
    print(
        f"#   decay rate {d['decay_rate']:.3f} 1/s (nominal), {d['worst_decay_rate']:.3f} 1/s "
        "(worst B3 error)"
    )
    print(
        f"#   spectral radius per tick {d['radius_plant']:.5f} (nominal), "
        f"{d['radius_worst']:.5f} (worst)"
    )
    print(f"#   steady position offset {d['offset']:.4f} m per m/s^2 of model error")
    print(f"#   {d['candidates']} designs on the grid met the margin")


def add_parsers(sub: Any) -> None:
    """Add ``replay``, ``identify``, ``calibrate``, ``experiment`` and ``design``
    to the ``twmr`` subparsers."""
    p = sub.add_parser("replay", help="replay a log through a controller")
    p.add_argument("log", metavar="LOG", help="a log (CSV or .parquet; docs/log_format.md)")
    p.add_argument("--controller", choices=kinds.NAMES, required=True, help="controller kind")
    p.add_argument("--model", metavar="FILE", help="the controller's robot (RobotParams TOML)")
    p.add_argument("--scenario", metavar="FILE", help="take [model] and the options from a file")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="a controller option")
    p.add_argument("--csv", metavar="CSV", help="write logged and replayed torques")
    p.set_defaults(run=_replay)
    i = sub.add_parser("identify", help="identify the robot's parameters from a log")
    i.add_argument("log", metavar="LOG")
    i.add_argument("--out", metavar="TOML", help="write the identified robot (RobotParams)")
    i.add_argument(
        "--prior", metavar="FILE", help="what is known of the robot, with its uncertainty"
    )
    i.add_argument(
        "--window", type=float, default=None, metavar="S", help="filter window (s; default 0.15)"
    )
    i.add_argument("--pitch-from", choices=["angle", "gyro"], default="angle")
    i.add_argument(
        "--wheel-radius",
        type=float,
        default=None,
        metavar="M",
        help="effective wheel radius (twmr calibrate; default: from the log's ref_d column)",
    )
    i.add_argument("--report", metavar="FILE", help="write the details (Markdown, or .json)")
    i.add_argument(
        "--compare", action="store_true", help="compare with the true robot of a simulated log"
    )
    i.set_defaults(run=_identify)
    c = sub.add_parser("calibrate", help="the effective wheel radius from a position reference")
    c.add_argument("log", metavar="LOG")
    c.add_argument(
        "--end-distance",
        type=float,
        default=None,
        metavar="M",
        help="the measured distance from the start to the end of a straight run",
    )
    c.add_argument("--column", default="ref_d", help="the reference column (default ref_d)")
    c.add_argument(
        "--nominal",
        type=float,
        default=None,
        metavar="M",
        help="the radius the log's d was computed with (default: its sensor description)",
    )
    c.set_defaults(run=_calibrate)
    x = sub.add_parser("experiment", help="what a log of a scenario would identify, beforehand")
    x.add_argument("scenario", metavar="SCENARIO.toml")
    x.add_argument("--prior", metavar="FILE", help="the robot expected (default: the file's)")
    x.set_defaults(run=_experiment)
    d = sub.add_parser("design", help="recommended PFC design for a robot file")
    d.add_argument("robot", metavar="ROBOT.toml")
    d.add_argument("--load-mass", type=float, default=None, metavar="KG")
    d.add_argument("--objective", choices=["offset", "speed"], default="offset")
    d.add_argument("--b3-error", type=float, default=0.10, metavar="F")
    d.add_argument(
        "--allow-implausible", action="store_true", help="accept a robot that is not a rigid body"
    )
    d.set_defaults(run=_design)

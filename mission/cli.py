"""`uav-hunt`: run scenarios, the paper's demo, the world process; list scenarios."""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from mission.scenario import Scenario

PROG = "uav-hunt"
DEMO_FIGURES = ("fig4", "fig5", "fig6", "fig7")
# The paper's comparisons: its baseline on each figure (reconstructions, see gcs/hunt/).
DEMO_BASELINES = (("fig4", "flocking"), ("fig5", "sliding_mode"), ("fig6", "sliding_mode"))


def _fail(message: str) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return 2


def _speed(text: str) -> float:
    from protocol.constants import check_speed_factor

    try:
        return check_speed_factor(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _seed(text: str) -> int:
    try:
        s = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if s < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {s}")
    return s


_SIGNING_HELP = (
    "MAVLink 2 signing key file (32 raw bytes or 64 hex characters; default: the hex in "
    "$UAV_HUNT_SIGNING_KEY, else no signing): the GCS signs every frame and accepts only "
    "signed ones; the vehicles a run starts get the key too"
)


_ZENOH_CONFIG_HELP = (
    "zenoh config (JSON5) of the router this run hosts: authentication, access control, TLS. "
    "The world and the vehicles use the client configs next to it (DIR/world.json5, "
    "DIR/vehicle<sysid>.json5 or DIR/vehicle.json5); see examples/zenoh/secure/README.md"
)


def _zenoh_config(args: argparse.Namespace) -> Path | None:
    """--zenoh-config as a path, checked to be a file (None when not given)."""
    from mission.errors import UserError

    value = getattr(args, "zenoh_config", None)
    if not value:
        return None
    path = Path(value)
    if not path.is_file():
        raise UserError(f"--zenoh-config {value}: no such file")
    if getattr(args, "inprocess", False):
        raise UserError("--zenoh-config goes with SITL or --external runs (no zenoh in-process)")
    return path


_ZENOH_LISTEN_HELP = (
    "the port of the zenoh router this run hosts, as tcp/127.0.0.1:PORT (default: a free "
    "port, printed at start): where `uav-hunt console --attach` watchers connect"
)


def _zenoh_listen(args: argparse.Namespace) -> int | None:
    """--zenoh-listen PROTO/127.0.0.1:PORT as the port (None when not given)."""
    from mission.errors import UserError

    value = getattr(args, "zenoh_listen", None)
    if not value:
        return None
    if getattr(args, "inprocess", False):
        raise UserError("--zenoh-listen goes with SITL or --external runs (no zenoh in-process)")
    _, _, address = value.partition("/")
    host, _, port = address.rpartition(":")
    if "/" not in value or host != "127.0.0.1" or not port.isdigit() or not 0 < int(port) < 65536:
        raise UserError(f"--zenoh-listen {value}: expected tcp/127.0.0.1:PORT (the router "
                        "listens on loopback only)")
    return int(port)


def _signing_key(args: argparse.Namespace) -> bytes | None:
    """The key of --signing-key FILE, else of UAV_HUNT_SIGNING_KEY (hex), else None."""
    from mission.errors import UserError
    from protocol.mavsign import SigningKeyError, key_from_env, load_key_file

    try:
        if getattr(args, "signing_key", None):
            return load_key_file(args.signing_key)
        return key_from_env()
    except SigningKeyError as e:
        raise UserError(f"--signing-key: {e}") from None


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__)
    p.add_argument(
        "--log-level",
        default="WARNING",
        type=str.upper,
        choices=["DEBUG", "INFO", "WARNING", "ERROR"],
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = sub.add_parser("run", help="fly one scenario and write its report and plots")
    run.add_argument("scenario", help="a scenario file, or a shipped name (see `scenarios`)")
    run.add_argument("--strategy", help="override the scenario's strategy")
    run.add_argument("--control", choices=["position", "attitude"])
    run.add_argument("--speed", type=_speed, help="simulation speed factor K")
    run.add_argument("--seed", type=_seed)
    run.add_argument("--out", type=Path, help="output folder (default runs/<scenario>)")
    mode = run.add_mutually_exclusive_group()
    mode.add_argument(
        "--inprocess",
        action="store_true",
        help="step the vehicle models in this process, in lockstep (fast, exact)",
    )
    mode.add_argument(
        "--external",
        action="store_true",
        help="fly vehicles that are already running (PX4 SITL, emulators)",
    )
    run.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="URL",
        help="with --external: connection per vehicle (default PX4 SITL ports)",
    )
    run.add_argument(
        "--on-abort",
        choices=["hold", "land"],
        default="hold",
        help="with --external: what vehicles do after a fault or Ctrl-C (default hold)",
    )
    run.add_argument("--signing-key", metavar="FILE", help=_SIGNING_HELP)
    run.add_argument("--zenoh-config", metavar="FILE", help=_ZENOH_CONFIG_HELP)
    run.add_argument("--zenoh-listen", metavar="ENDPOINT", help=_ZENOH_LISTEN_HELP)
    run.add_argument("--zenoh-connect", action="append", default=[], metavar="ENDPOINT",
                     help="another host's zenoh router to link the run's router to, e.g. "
                          "tcp/10.0.0.5:7447 (repeatable; docs/multihost.md)")
    run.add_argument("--no-world", action="store_true",
                     help="with --external: start no world, it runs elsewhere (`uav-hunt world` "
                          "on another host, reached through --zenoh-connect)")
    run.add_argument("--listen-host", metavar="ADDR",
                     help="with --external: listen for vehicle i on udpin://ADDR:14540+i (PX4 "
                          "SITL's ports on this machine's address ADDR) instead of 127.0.0.1")
    run.add_argument("--no-plots", action="store_true")
    run.add_argument("--json", action="store_true", help="print the report as JSON")

    demo = sub.add_parser("demo", help="the paper's Figs. 4-7 in one table")
    demo.add_argument("--out", type=Path, default=Path("runs/demo"))
    demo.add_argument(
        "--inprocess",
        action="store_true",
        help="in-process models instead of SITL processes (faster)",
    )
    demo.add_argument("--speed", type=_speed, help="simulation speed factor K")

    cmp = sub.add_parser(
        "compare", help="every scenario x strategy x seed: one table, compare.{json,md,png}"
    )
    cmp.add_argument("scenarios", nargs="+", metavar="SCENARIO",
                     help="scenario files or shipped names")
    cmp.add_argument("--strategies", default="pso,flocking,sliding_mode",
                     help="comma-separated (default pso,flocking,sliding_mode)")
    cmp.add_argument("--seeds", type=int, default=1, help="seeds 1..N per pair (default 1)")
    cmp.add_argument("--inprocess", action="store_true",
                     help="in-process models, in parallel processes (default: SITL, in turn)")
    cmp.add_argument("--control", choices=["position", "attitude"])
    cmp.add_argument("--speed", type=_speed, help="simulation speed factor K of every run "
                     "(default: each scenario's)")
    cmp.add_argument("--jobs", type=int, help="worker processes for in-process runs "
                     "(default: the number of cores)")
    cmp.add_argument("--out", type=Path, default=Path("runs/compare"))
    cmp.add_argument("--no-plots", action="store_true", help="no per-run plots")

    con = sub.add_parser(
        "console", help="the operator console: see the fleet and the hunt live, command it"
    )
    con.add_argument("scenario", nargs="?",
                     help="a scenario file, or a shipped name (see `scenarios`)")
    con.add_argument("--strategy", help="the strategy of the first hunt (`strategy` changes it)")
    con.add_argument("--control", choices=["position", "attitude"])
    con.add_argument("--speed", type=_speed, help="simulation speed factor K")
    con.add_argument("--seed", type=_seed)
    con.add_argument("--out", type=Path, help="run folder (default runs/<scenario>-console)")
    con_mode = con.add_mutually_exclusive_group()
    con_mode.add_argument("--inprocess", action="store_true",
                          help="step the vehicle models in this process, paced to the clock")
    con_mode.add_argument("--external", action="store_true",
                          help="attach to vehicles that are already running")
    con.add_argument("--connect", action="append", default=[], metavar="URL",
                     help="with --external: connection per vehicle (default PX4 SITL ports)")
    con.add_argument("--signing-key", metavar="FILE", help=_SIGNING_HELP)
    con.add_argument("--zenoh-config", metavar="FILE", help=_ZENOH_CONFIG_HELP
                     + "; with --attach: the watcher's own client config")
    con.add_argument("--zenoh-listen", metavar="ENDPOINT", help=_ZENOH_LISTEN_HELP)
    con.add_argument("--no-plots", action="store_true")
    con.add_argument("--attach", action="store_true",
                     help="watch a running `uav-hunt run` or console, read-only, over zenoh "
                     "(no SCENARIO)")
    con.add_argument("--arena", help="with --attach: the arena to watch (default: the only "
                     "ground station up, or the SCENARIO's)")
    con.add_argument("--zenoh-connect", action="append", default=[], metavar="ENDPOINT",
                     help="with --attach: the zenoh router to connect to (repeatable; default "
                     "tcp/127.0.0.1:7447; `uav-hunt run` prints its own)")

    sub.add_parser("scenarios", help="list the shipped scenarios")
    from mission.standalone import add_vehicles_parser, add_world_parser

    add_world_parser(sub)
    add_vehicles_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=args.log_level, format="%(levelname)s %(name)s: %(message)s")
    from mission.errors import MissionError

    try:
        if args.command == "scenarios":
            return _scenarios()
        if args.command == "run":
            return _run(args)
        if args.command == "demo":
            return _demo(args)
        if args.command == "console":
            return _console(args)
        if args.command == "compare":
            return _compare(args)
        if args.command == "world":
            from mission.standalone import run_world

            return run_world(args)
        if args.command == "vehicles":
            from mission.standalone import run_vehicles

            return run_vehicles(args)
    except KeyboardInterrupt:
        print(f"\n{PROG}: interrupted; all processes stopped", file=sys.stderr)
        return 130
    except MissionError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return e.exit_code
    return 2


def _load(name: str, args: argparse.Namespace) -> Scenario:
    from mission.scenario import find_scenario, load_scenario

    scenario = load_scenario(find_scenario(name))
    return scenario.with_overrides(
        strategy=getattr(args, "strategy", None),
        control=getattr(args, "control", None),
        speed_factor=getattr(args, "speed", None),
        seed=getattr(args, "seed", None),
    )


def _scenarios() -> int:
    from mission.scenario import find_scenario, list_scenarios, load_scenario

    for name in list_scenarios():
        s = load_scenario(find_scenario(name))
        print(f"{name:<18} {s.vehicles.count:>2} hunters  {s.description}")
    return 0


def _run(args) -> int:
    from mission.backends.contract import RunMode
    from mission.run import RunOptions, execute_run, speed_policy

    scenario = _load(args.scenario, args)
    mode: RunMode = "inprocess" if args.inprocess else "external" if args.external else "sitl"
    scenario, warning = speed_policy(scenario, mode, args.control, insist=args.speed is not None)
    if warning:
        print(f"{PROG}: warning: {warning}", file=sys.stderr)
    if args.connect and mode != "external":
        return _fail("--connect goes with --external")
    for flag, given in (("--no-world", args.no_world), ("--listen-host", args.listen_host)):
        if given and mode != "external":
            return _fail(f"{flag} goes with --external")
    if args.zenoh_connect and mode == "inprocess":
        return _fail("--zenoh-connect goes with SITL or --external runs (no zenoh in-process)")
    out = args.out or Path("runs") / scenario.name
    options = RunOptions(
        out_dir=out,
        mode=mode,
        control=args.control,
        plots=not args.no_plots,
        progress=not args.json,
        external_connections=tuple(args.connect),
        on_abort=args.on_abort,
        listen_host=args.listen_host,
        zenoh_connect=tuple(args.zenoh_connect),
        world=not args.no_world,
        signing_key=_signing_key(args),
        zenoh_config=_zenoh_config(args),
        zenoh_listen_port=_zenoh_listen(args),
    )
    report = execute_run(scenario, options)
    if args.json:
        from mission.analysis.report import report_json

        print(report_json(report))
    else:
        _summary(report, out)
    return 0 if report["captured"] else 1


def _console(args) -> int:
    from mission.backends.contract import RunMode
    from mission.console.app import run_console
    from mission.run import RunOptions, speed_policy
    from mission.strategies import AVAILABLE

    if args.attach:
        return _attach(args)
    if args.scenario is None:
        return _fail("console: give a SCENARIO (or --attach to watch a running ground station)")
    if args.arena or args.zenoh_connect:
        return _fail("--arena and --zenoh-connect go with --attach")
    scenario = _load(args.scenario, args)
    if scenario.strategy.name not in AVAILABLE:
        return _fail(f"--strategy: unknown {scenario.strategy.name!r} "
                     f"(available: {', '.join(AVAILABLE)})")
    mode: RunMode = "inprocess" if args.inprocess else "external" if args.external else "sitl"
    scenario, warning = speed_policy(scenario, mode, args.control, insist=args.speed is not None)
    if warning:
        print(f"{PROG}: warning: {warning}", file=sys.stderr)
    if args.connect and mode != "external":
        return _fail("--connect goes with --external")
    options = RunOptions(
        out_dir=args.out or Path("runs") / f"{scenario.name}-console",
        mode=mode,
        control=args.control,
        plots=not args.no_plots,
        progress=False,
        external_connections=tuple(args.connect),
        signing_key=_signing_key(args),
        zenoh_config=_zenoh_config(args),
        zenoh_listen_port=_zenoh_listen(args),
    )
    return run_console(scenario, options)


def _attach(args) -> int:
    """console --attach: a read-only watcher of a ground station, over zenoh alone."""
    from mission.console.attach import run_attach
    from mission.errors import UserError
    from protocol.keys import InvalidName, validate_arena
    from protocol.zenoh_session import ZenohConfigError, ZenohOptions, ZenohUnavailable

    flying = [f"--{n.replace('_', '-')}" for n in ("inprocess", "external", "strategy",
              "control", "speed", "seed", "out", "signing_key", "zenoh_listen")
              if getattr(args, n, None)] + (["--connect"] if args.connect else [])
    if flying:
        return _fail(f"--attach watches, it flies nothing: {', '.join(flying)} not with it")
    arena = args.arena
    if arena is None and args.scenario is not None:
        arena = _load(args.scenario, args).arena.name
    try:
        if arena is not None:
            validate_arena(arena)
    except InvalidName as e:
        return _fail(f"--arena: {e}")
    config = Path(args.zenoh_config) if args.zenoh_config else None
    if config is not None and not config.is_file():
        raise UserError(f"--zenoh-config {args.zenoh_config}: no such file")
    options = ZenohOptions(connect=tuple(args.zenoh_connect), config_file=config)
    try:
        return run_attach(arena, options)
    except (ZenohUnavailable, ZenohConfigError) as e:
        raise UserError(str(e)) from None


def _metres(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f} m"


def _summary(report: dict, out: Path) -> None:
    cap = (
        f"captured in {report['capture_time_s']:.2f} s"
        if report["captured"]
        else "NOT captured within the time limit"
    )
    print(
        f"{report['scenario']}: {cap}; total path {_metres(report['total_path_length_m'])} "
        f"(lower bound {_metres(report['lower_bound_m'])}); collisions {report['collisions']}; "
        f"min separation {_metres(report['min_separation_m'])}"
    )
    faults = report.get("faults", [])
    if faults:
        kinds = sorted({f["what"] for f in faults})
        lost = report.get("picture_lost_s", 0.0)
        extra = f", {lost:.1f} s without a picture" if lost else ""
        print(f"{len(faults)} fault(s): {', '.join(kinds)}{extra} (see report.json)")
    late = report.get("late_ticks", 0)
    if late:
        print(f"the GCS ticked late {late} time(s), up to {report['max_tick_gap_s']:.2f} s "
              "between set-points (many: the machine is short of CPU, a lower --speed helps)")
    print(f"report, trajectories and plots in {out}/")


def _compare(args) -> int:
    from mission.analysis.compare import run_compare
    from mission.analysis.report import format_table
    from mission.errors import UserError
    from mission.scenario import find_scenario, load_scenario
    from mission.strategies import AVAILABLE

    strategies = [s.strip() for s in args.strategies.split(",") if s.strip()]
    if not strategies:
        raise UserError("--strategies: give at least one strategy")
    unknown = [s for s in strategies if s not in AVAILABLE]
    if unknown:
        raise UserError(f"--strategies: unknown {', '.join(unknown)} "
                        f"(known: {', '.join(AVAILABLE)})")
    if args.seeds < 1:
        raise UserError(f"--seeds must be >= 1, got {args.seeds}")
    if args.jobs is not None and args.jobs < 1:
        raise UserError(f"--jobs must be >= 1, got {args.jobs}")
    for name in args.scenarios:
        load_scenario(find_scenario(name))  # a bad scenario fails before any run
    from mission.backends.contract import RunMode

    mode: RunMode = "inprocess" if args.inprocess else "sitl"
    t0 = time.monotonic()
    rows = run_compare(
        args.scenarios,
        strategies,
        args.seeds,
        args.out,
        mode=mode,
        control=args.control,
        jobs=args.jobs,
        plots=not args.no_plots,
        speed=args.speed,
    )
    print(format_table(rows))
    print(
        f"{len(rows)} rows, {sum(r['runs'] for r in rows)} runs in "
        f"{time.monotonic() - t0:.0f} s; compare.json, compare.md, compare.png and one "
        f"folder per run in {args.out}/"
    )
    return 0 if all(r["captured"] == r["runs"] for r in rows) else 1


def _demo(args) -> int:
    from mission.analysis.compare import aggregate
    from mission.analysis.report import format_table
    from mission.backends.contract import RunMode
    from mission.run import RunOptions, execute_run

    rows = []
    t0 = time.monotonic()
    mode: RunMode = "inprocess" if args.inprocess else "sitl"
    print(
        f"{PROG} demo: the seed paper's Figs. 4-7, {mode} "
        f"({'vehicle processes over MAVLink + zenoh' if mode == 'sitl' else 'lockstep'})",
        file=sys.stderr,
    )
    runs = [(fig, None) for fig in DEMO_FIGURES] + list(DEMO_BASELINES)
    for fig, strategy in runs:
        scenario = _load(fig, args)
        if strategy is not None:
            scenario = scenario.with_overrides(strategy=strategy)
        label = fig if strategy is None else f"{fig} {strategy}"
        print(f"-- {label}: {scenario.description}", file=sys.stderr)
        out = args.out / (fig if strategy is None else f"{fig}-{strategy}")
        report = execute_run(scenario, RunOptions(out_dir=out, mode=mode))
        rows.append(report)
    print(format_table(aggregate(rows)))
    (args.out / "summary.json").write_text(json.dumps(rows, indent=1, default=str))
    print(
        "\nflocking and sliding_mode are this project's reconstructions of the paper's baselines"
        " (its refs. [1, 2] and [4]);\nthe paper m column is what the paper reports for them."
    )
    print(f"plots and reports in {args.out}/<figure>/ ({time.monotonic() - t0:.0f} s)")
    return 0 if all(r["captured"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())

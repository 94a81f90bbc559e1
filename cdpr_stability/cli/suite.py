"""Suite commands: ``up`` (start the nodes), ``demo`` (the README's main job), ``replay`` (a bag).

Every process is started with :func:`cdpr_stability.rosenv.child_environment` (loopback
discovery, the chosen ROS_DOMAIN_ID, a temporary ROS_LOG_DIR).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
from pathlib import Path

# one parser of positive numbers for every command (a finite number > 0, else a one-line refusal)
from cdpr_stability.cli.arguments import nonnegative, positive

DEMO_RUNS = (("pid", 0.5), ("pd", 0.8))


def _domain_id(text: str) -> int:
    from cdpr_stability.rosenv import RosEnvironmentError, check_domain_id

    try:
        return check_domain_id(text, "--domain-id")
    except RosEnvironmentError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def register(subparsers: argparse._SubParsersAction) -> None:
    up = subparsers.add_parser(
        "up", help="start plant, monitor and recorder (and a scenario player) as separate processes",
        description="Start the node suite in namespace /cdpr; stop with Ctrl-C, after --duration, or when "
                    "the --scenario is done. Exit status 1 if a node crashed.")
    up.add_argument("--params", type=Path, help="ROS params YAML (default: the shipped config/params.yaml)")
    up.add_argument("--scenario", type=Path, help="scenario YAML to play (e.g. config/demo_scenario.yaml)")
    up.add_argument("--controller", choices=("pd", "pid"), help="plant controller (default from --params)")
    up.add_argument("--omega0", type=positive, help="controller natural frequency [rad/s]")
    up.add_argument("--bag-dir", type=Path, help="bag directory to record (default bags/<timestamp>)")
    up.add_argument("--no-record", action="store_true", help="do not start the recorder")
    up.add_argument("--no-monitor", action="store_true", help="do not start the monitor")
    up.add_argument("--viz", action="store_true", help="also start the visualizer (RViz / Foxglove markers)")
    up.add_argument("--domain-id", type=_domain_id, help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else a random one per run)")
    up.add_argument("--duration", type=nonnegative, default=0.0, help="stop after S wall seconds [s] (0: no limit)")
    up.add_argument("--time-scale", type=positive, help="simulated seconds per wall-clock second")
    up.add_argument("--summary", type=Path, help="scenario summary JSON (default <log dir>/summary.json)")
    up.add_argument("--log-dir", type=Path, help="node logs (default: a new temporary directory)")
    up.add_argument("-v", "--verbose", action="store_true", help="also print every node's output")
    up.set_defaults(handler=run_up_command)

    demo = subparsers.add_parser(
        "demo", help="run the suite on the demo scenario for both controllers; bags, PNGs and a table",
        description="For PID (ω0=0.5) and PD (ω0=0.8): `up` with the demo scenario, a bag per run under "
                    "--out, a PNG per run, then a summary table.")
    demo.add_argument("--out", type=Path, default=Path("bags"), help="output folder (default bags/)")
    demo.add_argument("--scenario", type=Path, help="scenario YAML (default: the shipped demo_scenario.yaml)")
    demo.add_argument("--time-scale", type=positive, default=5.0, help="simulated s per wall s (default 5)")
    demo.add_argument("--domain-id", type=_domain_id, help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else a random one per run)")
    demo.add_argument("--params", type=Path, help="ROS params YAML (default: the shipped config/params.yaml)")
    demo.add_argument("-v", "--verbose", action="store_true", help="also print every node's output")
    demo.set_defaults(handler=run_demo)

    replay = subparsers.add_parser(
        "replay", help="republish a bag with its original timing and QoS",
        description="Republish the messages of a bag (a rosbag2 MCAP directory or .mcap file) on the ROS graph, with their recorded timing (scaled by --rate) and each topic's recorded QoS (latched topics stay latched). Only message types known here are replayed; the bag is read with bounded memory and a corrupt file is a one-line error.")
    replay.add_argument("bag", type=Path, help="bag directory (or .mcap file)")
    replay.add_argument("--rate", type=positive, default=1.0, help="playback speed (default 1)")
    replay.add_argument("--topics", nargs="+", help="topics to replay (default: all)")
    replay.add_argument("--domain-id", type=_domain_id, help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else a random one per run)")
    replay.set_defaults(handler=run_replay)


# ----------------------------------------------------------------------------------- up
def run_up_command(args: argparse.Namespace) -> int:
    from cdpr_stability.cli.launcher import UpOptions, default_domain_id, run_up

    options = UpOptions(
        params_file=args.params, scenario=args.scenario, controller=args.controller, omega0=args.omega0,
        bag_dir=args.bag_dir, domain_id=default_domain_id() if args.domain_id is None else args.domain_id,
        duration_s=args.duration, time_scale=args.time_scale, summary_file=args.summary, log_dir=args.log_dir,
        monitor=not args.no_monitor, recorder=not args.no_record, visualizer=args.viz, verbose=args.verbose)
    code = check_up_inputs(options)
    if code:
        return code
    print(f"up: domain {options.domain_id}, namespace /cdpr" + ("" if options.scenario is None else
                                                                 f", scenario {options.scenario}"), flush=True)
    result = run_up(options)
    codes = ", ".join(f"{name} {code}" for name, code in result.exit_codes.items())
    print(f"up: stopped ({codes}); logs in {result.log_dir}", flush=True)
    if result.summary_file is not None and result.summary_file.is_file():
        print(f"up: summary {result.summary_file}", flush=True)
    return result.returncode


def check_up_inputs(options) -> int:
    """The scenario and the params file checked before any process starts: 0, or 2 after one line.

    The params file is checked by every node it is for (each built once with ``--check-parameters``):
    the same declarations, types and ranges as when it runs, about 2 s for the suite."""
    import tempfile

    from cdpr_stability.rosenv import InputError, load_params_file
    from cdpr_stability.cli.launcher import check_commands, find_config, up_commands
    from cdpr_stability.suite.scenario import ScenarioError, load_scenario

    try:
        if options.scenario is not None:
            load_scenario(options.scenario)
        load_params_file(options.params_file or find_config("params.yaml"))
    except (ScenarioError, InputError) as error:
        print(f"up: {error}", file=sys.stderr)
        return 2
    errors = check_commands(up_commands(options, Path(tempfile.mkdtemp(prefix="cdpr_check_"))), options.domain_id)
    if errors:
        print(f"up: {errors[0]}" + (f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""), file=sys.stderr)
        return 2
    return 0


# --------------------------------------------------------------------------------- demo
def run_demo(args: argparse.Namespace) -> int:
    import tempfile

    import numpy as np

    from cdpr_stability.cli.launcher import UpOptions, default_domain_id, find_config, run_up
    from cdpr_stability.suite.plot import format_table, plot_run

    chosen_domain = args.domain_id if args.domain_id is not None else default_domain_id()  # $ROS_DOMAIN_ID
    scenario = args.scenario or find_config("demo_scenario.yaml")
    code = check_up_inputs(UpOptions(params_file=args.params, scenario=scenario, bag_dir=args.out / "check",
                                     domain_id=chosen_domain, time_scale=args.time_scale))
    if code:
        return code
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    rows, status = [], 0
    for controller, omega0 in DEMO_RUNS:
        name = f"demo_{controller}"
        bag_dir, png = out / name, out / f"{name}.png"
        _remove_bag(bag_dir)
        log_dir = Path(tempfile.mkdtemp(prefix=f"cdpr_{name}_"))
        domain_id = chosen_domain
        print(f"\n=== {controller.upper()} ω0={omega0}: scenario {scenario}, x{args.time_scale}, "
              f"domain {domain_id}, bag {bag_dir} ===", flush=True)
        result = run_up(UpOptions(
            params_file=args.params, scenario=scenario, controller=controller, omega0=omega0, bag_dir=bag_dir,
            domain_id=domain_id, time_scale=args.time_scale, summary_file=log_dir / "summary.json",
            log_dir=log_dir, verbose=args.verbose, duration_s=900.0, player_prefix=f"  {controller:>3} "))
        summary = _read_json(result.summary_file)
        row = {"controller": f"{controller.upper()} ω0={omega0}", "returncode": result.returncode,
               "bag": str(bag_dir), "png": ""}
        if summary:
            by_reason = dict(summary.get("by_reason", {}))
            row["accepted"] = by_reason.pop("ACCEPTED", 0)
            row["rejected_by_reason"] = by_reason
        if bag_dir.is_dir():
            try:
                data = load_run_data(bag_dir, title=f"{controller.upper()} ω0={omega0} — {Path(scenario).name} "
                                                     f"(time scale x{args.time_scale:g})")
                data.safety_margin = _monitor_safety_margin(args.params or find_config("params.yaml"))
                plot_run(data, png)
                row["png"] = str(png)
                row["min_margin"] = float(data.margin[np.isfinite(data.margin)].min()) \
                    if np.isfinite(data.margin).any() else None
                if len(data.position):
                    row["final_position"] = [float(c) for c in data.position[-1]]
            except Exception as error:  # noqa: BLE001 - the run is reported, the demo goes on
                print(f"demo: cannot plot {bag_dir}: {type(error).__name__}: {error}", file=sys.stderr)
                status = 1
        if summary and row.get("min_margin") is None:
            row["min_margin"] = summary.get("min_margin")
        if summary and "final_position" not in row:
            row["final_position"] = summary.get("final_position")
        rows.append(row)
        if result.returncode != 0:
            status = 1
            print(f"demo: {name} failed (exit {result.returncode}); logs in {result.log_dir}", file=sys.stderr)
    print("\n" + format_table(rows), flush=True)
    return status


def _remove_bag(path: Path) -> None:
    """Delete a previous demo bag (only if it looks like a bag directory)."""
    if path.is_dir() and all(p.name == "metadata.yaml" or p.suffix == ".mcap" or p.name.endswith(".tmp")
                             for p in path.iterdir()):
        shutil.rmtree(path)
    elif path.exists():
        raise FileExistsError(f"{path} exists and is not a bag directory: not overwriting it")


def _monitor_safety_margin(params_file: Path) -> float | None:
    """The monitor's safety_margin in a params file (``/cdpr/monitor`` or ``/**``), if set."""
    import yaml

    try:
        loaded = yaml.safe_load(Path(params_file).read_text(encoding="utf-8")) or {}
    except (OSError, yaml.YAMLError):
        return None
    for key in ("/cdpr/monitor", "monitor", "/**"):
        value = ((loaded.get(key) or {}).get("ros__parameters") or {}).get("safety_margin")
        if isinstance(value, (int, float)):
            return float(value)
    return 0.01  # the monitor's default


def _read_json(path: Path | None) -> dict | None:
    if path is None or not path.is_file():
        return None
    return json.loads(path.read_text(encoding="utf-8"))


def load_run_data(bag_dir: Path, title: str = ""):
    """Deserialise a run's bag into :class:`cdpr_stability.suite.plot.RunData`."""
    import numpy as np
    from rclpy.serialization import deserialize_message

    from cdpr_stability.bag import BagReader
    from cdpr_stability.nodes.recorder import import_message_class
    from cdpr_stability.suite.plot import RunData

    data = RunData(title=title)
    t_state, sim_time, position, reference, tensions, t_margin, margin, requests, accepted = ([] for _ in range(9))
    t0 = None
    with BagReader(bag_dir) as bag:
        classes = {}
        for name, info in bag.topics.items():
            try:
                classes[name] = import_message_class(info.type)
            except (ImportError, AttributeError):
                continue
        for message in bag.messages():
            if message.topic not in classes:
                continue
            t0 = message.log_time_ns if t0 is None else t0
            t = (message.log_time_ns - t0) * 1e-9
            leaf = message.topic.rsplit("/", 1)[-1]
            kind = message.type.rsplit("/", 1)[-1]
            if kind == "PlantState":
                msg = deserialize_message(message.data, classes[message.topic])
                t_state.append(t)
                sim_time.append(msg.sim_time)
                position.append((msg.position.x, msg.position.y))
                reference.append((msg.reference.x, msg.reference.y))
                tensions.append(tuple(msg.cable_tensions))
            elif kind == "StabilityMargin":
                msg = deserialize_message(message.data, classes[message.topic])
                t_margin.append(t)
                margin.append(msg.margin)
            elif kind == "DomainDescription":
                msg = deserialize_message(message.data, classes[message.topic])
                data.boundaries = [(np.array([(p.x, p.y) for p in b.vertices], dtype=float).reshape(-1, 2),
                                    np.array(list(b.kinds), dtype=int), bool(b.closed)) for b in msg.boundaries]
            elif kind == "ReferenceVerdict":
                msg = deserialize_message(message.data, classes[message.topic])
                x, y = msg.request.point.x, msg.request.point.y
                if math.isfinite(x) and math.isfinite(y):
                    requests.append((x, y))
                    accepted.append(bool(msg.accepted))
            elif kind == "PlantConfiguration" and leaf == "configuration":
                msg = deserialize_message(message.data, classes[message.topic])
                data.winders = np.array([(p.x, p.y) for p in msg.winders], dtype=float)
                data.controller = msg.controller
    data.t_state = np.array(t_state, dtype=float)
    data.sim_time = np.array(sim_time, dtype=float)
    data.position = np.array(position, dtype=float).reshape(-1, 2)
    data.reference = np.array(reference, dtype=float).reshape(-1, 2)
    data.tensions = np.array(tensions, dtype=float).reshape(-1, 3)
    data.t_margin = np.array(t_margin, dtype=float)
    data.margin = np.array(margin, dtype=float)
    data.requests = np.array(requests, dtype=float).reshape(-1, 2)
    data.accepted = np.array(accepted, dtype=bool)
    return data


# ------------------------------------------------------------------------------- replay
def run_replay(args: argparse.Namespace) -> int:
    import tempfile

    from cdpr_stability.cli.launcher import Supervisor, default_domain_id, node_command

    domain_id = default_domain_id() if args.domain_id is None else args.domain_id
    from cdpr_stability.bag.reader import BagReader, BagReadError

    try:  # the bag is checked here first: one line and exit 2 before any process starts
        with BagReader(args.bag) as bag:
            types = {info.type for name, info in bag.topics.items() if not args.topics or name in args.topics}
        if types and not any(_importable(t) for t in types):
            raise BagReadError(f"{args.bag}: nothing to replay: no message type of the bag is known here "
                               f"({', '.join(sorted(types))[:200]})")
    except BagReadError as error:
        print(f"replay: {error}", file=sys.stderr)
        return 2
    parameters = {"bag": str(args.bag.resolve()), "rate": float(args.rate)}
    if args.topics:
        parameters["topics"] = list(args.topics)
    supervisor = Supervisor(domain_id, tempfile.mkdtemp(prefix="cdpr_replay_"))
    print(f"replay: {args.bag} at x{args.rate:g} on domain {domain_id}", flush=True)
    managed = supervisor.start("replay", node_command("cdpr_stability.nodes.replay", parameters=parameters),
                               stream=True, expected_exit=True)
    try:
        managed.process.wait()
    except KeyboardInterrupt:
        pass
    finally:
        code = supervisor.stop(managed)
    return 0 if code in (0, -2) else code


def _importable(type_name: str) -> bool:
    from cdpr_stability.nodes.recorder import import_message_class

    try:
        import_message_class(type_name)
    except (ImportError, AttributeError):
        return False
    return True

"""Starts the node suite as separate processes and supervises them (no rclpy).

``cdpr-stability up`` = :func:`run_up`: recorder, plant, monitor (and optionally the visualizer and
the scenario player) are started as ``python -m cdpr_stability.nodes.X --ros-args -r __ns:=/cdpr
--params-file FILE -p ...``, each in its own session (a terminal Ctrl-C reaches only the
launcher, which then stops the nodes once, in order) and with the loopback environment of
:func:`cdpr_stability.rosenv.child_environment`. Stopping is SIGINT, then SIGTERM, then SIGKILL
after ``stop_timeout_s`` each.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from cdpr_stability.rosenv import child_environment, environment_domain_id

NAMESPACE = "/cdpr"
PACKAGE = "cdpr_stability"


def find_config(name: str) -> Path:
    """A file shipped in ``config/``: the source tree's, else the installed ``share/cdpr_stability/config``."""
    candidates = [Path(__file__).resolve().parents[2] / "config" / name,
                  Path(sys.prefix) / "share" / PACKAGE / "config" / name]
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            candidates.append(Path(prefix) / "share" / PACKAGE / "config" / name)
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"config file {name!r} not found in {[str(c.parent) for c in candidates]}")


def default_domain_id() -> int:
    """$ROS_DOMAIN_ID when the user set one (to reach the suite with their own tools), else a fresh
    random one per run, so that two runs on one machine never see each other. A value out of range
    or not a number raises :class:`cdpr_stability.rosenv.RosEnvironmentError` (one line)."""
    domain_id = environment_domain_id()
    return random.randint(1, 100) if domain_id is None else domain_id


def ros_value(value) -> str:
    """A Python value as a ``-p name:=value`` YAML literal."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(ros_value(v) for v in value) + "]"
    if isinstance(value, str):
        return "'" + value.replace("'", "''") + "'" if value == "" or any(c in value for c in ":[]{},#&*!|>'\"%@`") else value
    return str(value)


def node_command(module: str, *, namespace: str = NAMESPACE, params_file: str | Path | None = None,
                 parameters: dict | None = None, python: str = sys.executable) -> list[str]:
    argv = [python, "-m", module, "--ros-args", "-r", f"__ns:={namespace}"]
    if params_file is not None:
        argv += ["--params-file", str(params_file)]
    for name, value in (parameters or {}).items():
        argv += ["-p", f"{name}:={ros_value(value)}"]
    return argv


@dataclass
class ManagedProcess:
    name: str
    argv: list[str]
    log_path: Path
    process: subprocess.Popen | None = None
    expected_exit: bool = False  # the scenario player ends on its own
    stopped_by_us: bool = False
    escalation: str = ""  # "", "SIGTERM" or "SIGKILL" if SIGINT did not stop it in time
    _pump: threading.Thread | None = None

    @property
    def returncode(self) -> int | None:
        return None if self.process is None else self.process.poll()

    def tail(self, lines: int = 20) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""


class Supervisor:
    """Starts processes with the loopback environment and stops them in reverse order."""

    def __init__(self, domain_id: int, log_dir: str | Path, *, echo: Callable[[str], None] | None = None,
                 stop_timeout_s: float = 10.0) -> None:
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.env = child_environment(domain_id, str(self.log_dir / "ros"))
        self.echo = echo or (lambda line: print(line, flush=True))
        self.stop_timeout_s = stop_timeout_s
        self.processes: list[ManagedProcess] = []

    def start(self, name: str, argv: Sequence[str], *, stream: bool = False, prefix: str = "",
              expected_exit: bool = False, cwd: str | Path | None = None) -> ManagedProcess:
        """Start ``argv``; its output goes to ``<log_dir>/<name>.log`` (and to ``echo`` if ``stream``)."""
        managed = ManagedProcess(name=name, argv=list(argv), log_path=self.log_dir / f"{name}.log",
                                 expected_exit=expected_exit)
        log = open(managed.log_path, "w", encoding="utf-8")
        if stream:
            managed.process = subprocess.Popen(managed.argv, env=self.env, stdout=subprocess.PIPE,
                                               stderr=subprocess.STDOUT, text=True, bufsize=1,
                                               start_new_session=True, cwd=cwd)
            managed._pump = threading.Thread(target=_pump, args=(managed.process.stdout, log, self.echo, prefix),
                                             daemon=True)
            managed._pump.start()
        else:
            managed.process = subprocess.Popen(managed.argv, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                               start_new_session=True, cwd=cwd)
            log.close()
        self.processes.append(managed)
        return managed

    def unexpected_exits(self) -> list[ManagedProcess]:
        return [p for p in self.processes if p.returncode is not None and not p.stopped_by_us
                and not (p.expected_exit and p.returncode == 0)]

    def stop(self, managed: ManagedProcess) -> int:
        """SIGINT, then SIGTERM, then SIGKILL (``stop_timeout_s`` each); returns the exit code."""
        proc = managed.process
        if proc is None:
            return 0
        if proc.poll() is None:
            managed.stopped_by_us = True
            for sig, label in ((signal.SIGINT, ""), (signal.SIGTERM, "SIGTERM"), (signal.SIGKILL, "SIGKILL")):
                try:
                    proc.send_signal(sig)
                except ProcessLookupError:
                    break
                managed.escalation = label or managed.escalation
                try:
                    proc.wait(timeout=self.stop_timeout_s)
                    break
                except subprocess.TimeoutExpired:
                    continue
            proc.wait()
        if managed._pump is not None:
            managed._pump.join(timeout=2.0)
        return proc.returncode

    def stop_all(self) -> None:
        for managed in reversed(self.processes):
            self.stop(managed)


def _pump(stream: IO[str], log: IO[str], echo: Callable[[str], None], prefix: str) -> None:
    with log:
        for line in stream:
            log.write(line)
            log.flush()
            echo(prefix + line.rstrip("\n"))


@dataclass
class UpOptions:
    params_file: Path | None = None
    scenario: Path | None = None
    controller: str | None = None
    omega0: float | None = None
    bag_dir: Path | None = None
    domain_id: int = 0
    duration_s: float = 0.0  # 0: until the player ends (or Ctrl-C without a scenario)
    time_scale: float | None = None
    summary_file: Path | None = None
    log_dir: Path | None = None
    monitor: bool = True
    recorder: bool = True
    visualizer: bool = False  # markers/domain and markers/live for RViz / Foxglove
    verbose: bool = False
    wait_for_domain_s: float = 300.0
    stop_timeout_s: float = 10.0
    player_prefix: str = ""


@dataclass
class UpResult:
    returncode: int
    exit_codes: dict[str, int | None] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)
    log_dir: Path | None = None
    summary_file: Path | None = None
    bag_dir: Path | None = None
    interrupted: bool = False
    timed_out: bool = False


def up_commands(options: UpOptions, log_dir: Path) -> list[tuple[str, list[str], bool]]:
    """(name, argv, is_player) of every process ``up`` starts, in start order."""
    params_file = options.params_file or find_config("params.yaml")
    commands: list[tuple[str, list[str], bool]] = []
    if options.recorder:
        recorder = {}
        if options.bag_dir is not None:
            bag_dir = Path(options.bag_dir).resolve()
            recorder = {"output_dir": str(bag_dir.parent), "bag_name": bag_dir.name}
        commands.append(("recorder", node_command("cdpr_stability.nodes.recorder", params_file=params_file,
                                                  parameters=recorder), False))
    plant = {}
    if options.controller is not None:
        plant["controller"] = options.controller
    if options.omega0 is not None:
        plant["omega0"] = float(options.omega0)
    if options.time_scale is not None:
        plant["time_scale"] = float(options.time_scale)
    commands.append(("plant", node_command("cdpr_stability.nodes.plant", params_file=params_file,
                                           parameters=plant), False))
    if options.monitor:
        commands.append(("monitor", node_command("cdpr_stability.nodes.monitor", params_file=params_file), False))
    if options.visualizer:
        commands.append(("visualizer", node_command("cdpr_stability.nodes.visualizer", params_file=params_file),
                         False))
    if options.scenario is not None:
        player = {
            "scenario_file": str(Path(options.scenario).resolve()),
            "summary_file": str(Path(options.summary_file or log_dir / "summary.json").resolve()),
            "wait_for_domain_s": float(options.wait_for_domain_s) if options.monitor else 0.0,
            "wait_for_subscribers": int(options.monitor) + int(options.recorder),
            "wait_for_state_subscribers": 1 + int(options.monitor) + int(options.recorder),
            # the recorder must have matched the monitor's verdict publisher, which the player cannot see;
            # a participant that missed the other's initial announcements waits for the next periodic one
            # (Fast DDS: every 3 s)
            "settle_s": 3.5 if options.recorder and options.monitor else 0.5,
        }
        if options.time_scale is not None:
            player["time_scale"] = float(options.time_scale)
        commands.append(("scenario_player", node_command("cdpr_stability.nodes.scenario_player",
                                                         params_file=params_file, parameters=player), True))
    return commands


CHECK_OPTION = "--check-parameters"  # cdpr_stability.nodes.common.CHECK_OPTION (the launcher imports no node)


def check_commands(commands: Sequence[tuple[str, list[str], bool]], domain_id: int,
                   timeout_s: float = 120.0) -> list[str]:
    """Run every node command once with ``--check-parameters`` (in parallel: each builds its node with
    the same params file and overrides, reports in one line and exits, talking to nobody); returns
    the error lines of the nodes that refused their parameters (exit 2)."""
    env = child_environment(domain_id, tempfile.mkdtemp(prefix="cdpr_check_"))
    checks = []
    for name, argv, _ in commands:
        checked = argv[:3] + [CHECK_OPTION] + argv[3:]  # python -m module --check-parameters --ros-args ...
        checks.append((name, subprocess.Popen(checked, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                              text=True, start_new_session=True)))
    errors = []
    deadline = time.monotonic() + timeout_s
    for name, proc in checks:
        try:
            _, stderr = proc.communicate(timeout=max(1.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            errors.append(f"{name}: the parameter check did not finish in {timeout_s:g} s")
            continue
        if proc.returncode != 0:
            lines = [line for line in stderr.splitlines() if line.strip() and not line.startswith("[")]
            errors.append(lines[-1] if lines else f"{name}: the parameter check exited with {proc.returncode}")
    return errors


def run_up(options: UpOptions, *, echo: Callable[[str], None] | None = None) -> UpResult:
    """Start the suite, wait for the player / duration / Ctrl-C, stop everything; see the module doc."""
    echo = echo or (lambda line: print(line, flush=True))
    log_dir = Path(options.log_dir or tempfile.mkdtemp(prefix="cdpr_up_"))
    supervisor = Supervisor(options.domain_id, log_dir, echo=echo, stop_timeout_s=options.stop_timeout_s)
    result = UpResult(returncode=0, log_dir=log_dir, bag_dir=options.bag_dir)
    commands = up_commands(options, log_dir)
    if options.scenario is not None:
        result.summary_file = Path(options.summary_file or log_dir / "summary.json")
    interrupted = threading.Event()

    def on_signal(signum, _frame):
        interrupted.set()

    previous = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, on_signal)
    player: ManagedProcess | None = None
    try:
        for name, argv, is_player in commands:
            managed = supervisor.start(name, argv, stream=options.verbose or is_player,
                                       prefix=options.player_prefix if is_player else f"[{name}] ",
                                       expected_exit=is_player)
            if is_player:
                player = managed
        deadline = time.monotonic() + options.duration_s if options.duration_s > 0 else None
        while not interrupted.is_set():
            if player is not None and player.returncode is not None:
                break
            if supervisor.unexpected_exits():
                break
            if deadline is not None and time.monotonic() >= deadline:
                result.timed_out = True
                break
            interrupted.wait(0.1)
        result.interrupted = interrupted.is_set()
        if player is not None and player.returncode == 0:
            time.sleep(0.5)  # let the recorder take the last verdicts and margins
    finally:
        crashed = supervisor.unexpected_exits()
        supervisor.stop_all()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    for managed in supervisor.processes:
        code = managed.returncode
        result.exit_codes[managed.name] = code
        if managed in crashed:
            result.failures.append(f"{managed.name} exited with code {code} while the suite was running")
        elif code != 0:
            how = f" (after {managed.escalation})" if managed.escalation else ""
            result.failures.append(f"{managed.name} exited with code {code}{how}")
    for failure in result.failures:
        echo(f"up: FAILED: {failure}")
        name = failure.split()[0]
        tail = next(p for p in supervisor.processes if p.name == name).tail()
        if tail:
            echo("\n".join(f"    {line}" for line in tail.splitlines()))
    if player is not None and not result.failures and not result.interrupted and result.timed_out:
        result.failures.append("the scenario did not finish within the duration")
        echo(f"up: FAILED: {result.failures[-1]}")
    unfinished = player is not None and result.interrupted and player.returncode != 0
    result.returncode = 1 if result.failures else (130 if unfinished else 0)
    return result

"""Three "hosts" on one machine: network namespaces joined through a bridge that lives in a fourth one.

Layout (10.77.0.0/24, nothing in the root namespace)::

    A (plant, 10.77.0.1) --veth0--+
    B (monitor, 10.77.0.2) --veth0--+-- hub: br0 (Linux bridge, no address)
    C (recorder, 10.77.0.3) --veth0--+

Every veth is created directly inside its namespaces (``ip -n NS link add ... peer ... netns hub``), so no
interface of this layout ever exists in the root namespace. Before any ROS process starts, each namespace is
asserted to hold only ``lo`` and its veth(s) (the hub: ``lo``, ``br0`` and the three veth ends), and no address
outside 127.0.0.0/8 and 10.77.0.0/24. Only inside these namespaces do processes use
``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``; in the root namespace everything stays on LOCALHOST. The namespaces
are deleted at teardown, also on failure.
"""

from __future__ import annotations

import ipaddress
import json
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

from cdpr_stability.rosenv import child_environment

ROOT = Path(__file__).resolve().parents[2]
sys.path[:0] = [str(ROOT / "tests"), str(ROOT / "tests" / "nodes")]
from process_helpers import stop_processes  # noqa: E402
from ros_helpers import node_command  # noqa: E402
PROBE = Path(__file__).with_name("probe.py")
SUBNET = ipaddress.ip_network("10.77.0.0/24")
HOSTS = {"A": "10.77.0.1", "B": "10.77.0.2", "C": "10.77.0.3"}
VETH = "veth0"  # the name of each host's end (namespaces have their own interface names)
BRIDGE = "br0"


PARAMS_FILE = ROOT / "config" / "params.yaml"


def node_argv(node: str, *parameters: str) -> list[str]:
    """``python -m cdpr_stability.nodes.<node>`` in /cdpr with the demo's params file and ``-p`` overrides."""
    return node_command(node, *parameters, params_file=PARAMS_FILE)


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], env={"PATH": os.environ.get("PATH", "/usr/sbin:/usr/bin:/sbin:/bin")},
                          capture_output=True, text=True, timeout=20, check=check)


def namespace_links(ns: str) -> dict[str, str]:
    """{interface name: link kind} of a namespace (from ``ip -d -o link``); kind '' for lo."""
    out = _ip("-n", ns, "-d", "-o", "link", "show").stdout
    links = {}
    for line in out.splitlines():
        name = line.split(":", 2)[1].strip().split("@")[0]
        kind = "veth" if " veth " in f" {line} " else "bridge" if " bridge " in f" {line} " else ""
        links[name] = kind
    return links


def namespace_addresses(ns: str) -> list[ipaddress.IPv4Interface | ipaddress.IPv6Interface]:
    out = _ip("-n", ns, "-o", "addr", "show").stdout
    addresses = []
    for line in out.splitlines():
        fields = line.split()
        family = fields.index("inet") if "inet" in fields else fields.index("inet6")
        addresses.append(ipaddress.ip_interface(fields[family + 1]))
    return addresses


def assert_isolated(ns: str, expected: dict[str, str]) -> None:
    """The network-safety rule: ``ns`` has exactly ``expected`` links (lo + veths [+ the hub's bridge]) and
    only loopback or 10.77.0.0/24 addresses (IPv6: loopback or link-local on the veth)."""
    links = namespace_links(ns)
    assert links == expected, f"namespace {ns} holds {links}, expected only {expected}"
    for address in namespace_addresses(ns):
        ok = (address.ip.is_loopback or address.ip in SUBNET
              or (address.version == 6 and address.ip.is_link_local))
        assert ok, f"namespace {ns} has address {address} outside lo / {SUBNET}"


class Network:
    """The four namespaces (unique names per run) and the processes started in them."""

    def __init__(self, tag: str, log_dir: Path, domain_id: int) -> None:
        self.ns = {host: f"cdpr{tag}{host.lower()}" for host in (*HOSTS, "hub")}
        self.log_dir = log_dir
        self.domain_id = domain_id
        self.processes: list[subprocess.Popen] = []
        self.created: list[str] = []

    # -- layout ----------------------------------------------------------------------------------
    def create(self) -> None:
        for name in self.ns.values():
            _ip("netns", "add", name)
            self.created.append(name)
        hub = self.ns["hub"]
        _ip("-n", hub, "link", "add", BRIDGE, "type", "bridge", "mcast_snooping", "0")
        for host, address in HOSTS.items():
            ns, peer = self.ns[host], f"h{host}"
            _ip("-n", ns, "link", "add", VETH, "type", "veth", "peer", "name", peer, "netns", hub)
            _ip("-n", hub, "link", "set", peer, "master", BRIDGE)
            _ip("-n", hub, "link", "set", peer, "up")
            _ip("-n", ns, "addr", "add", f"{address}/{SUBNET.prefixlen}", "dev", VETH)
            _ip("-n", ns, "link", "set", "lo", "up")
            _ip("-n", ns, "link", "set", VETH, "up")
            # multicast (SPDP discovery) leaves through the veth; there is no other route anyway
            _ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", VETH)
        _ip("-n", hub, "link", "set", BRIDGE, "up")
        _ip("-n", hub, "link", "set", "lo", "up")
        self.check()

    def check(self) -> None:
        for host in HOSTS:
            assert_isolated(self.ns[host], {"lo": "", VETH: "veth"})
        assert_isolated(self.ns["hub"], {"lo": "", BRIDGE: "bridge", **{f"h{h}": "veth" for h in HOSTS}})

    def set_link(self, host: str, up: bool) -> None:
        _ip("-n", self.ns[host], "link", "set", VETH, "up" if up else "down")

    def destroy(self) -> None:
        self.stop_all()
        for name in self.created:
            _ip("netns", "del", name, check=False)
        self.created.clear()

    # -- processes -------------------------------------------------------------------------------
    def environment(self, discovery: str = "SUBNET", peers: tuple[str, ...] = ()) -> dict[str, str]:
        """Inside a namespace: SUBNET discovery (the namespace holds only lo and its veth) or another range
        with static peers (addresses of the other hosts, in 10.77.0.0/24), the run's domain, a temp log dir;
        UDPv4 only, as between two machines (no shared-memory shortcut between "hosts")."""
        env = child_environment(self.domain_id, str(self.log_dir / "ros_log"))
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = discovery
        env.pop("ROS_STATIC_PEERS", None)
        if peers:
            assert all(ipaddress.ip_address(peer) in SUBNET for peer in peers), peers
            env["ROS_STATIC_PEERS"] = ";".join(peers)
        transports = os.environ.get("CDPR_MULTIHOST_TRANSPORTS", "UDPv4")
        if transports != "DEFAULT":  # DEFAULT: Fast DDS's own choice (SHM + UDPv4)
            env["FASTDDS_BUILTIN_TRANSPORTS"] = transports
        else:
            env.pop("FASTDDS_BUILTIN_TRANSPORTS", None)
        return env

    def start(self, host: str, argv: list[str], name: str, discovery: str = "SUBNET", peers: tuple[str, ...] = (),
              **kwargs) -> subprocess.Popen:
        self.check()  # the rule is asserted again right before a ROS process starts in a namespace
        out = open(self.log_dir / f"{name}.log", "w")
        proc = subprocess.Popen(["ip", "netns", "exec", self.ns[host], *argv], env=self.environment(discovery, peers),
                                stdout=out, stderr=subprocess.STDOUT, cwd=ROOT, **kwargs)
        proc.log_path = self.log_dir / f"{name}.log"
        self.processes.append(proc)
        return proc

    def node(self, host: str, node: str, *parameters: str, name: str | None = None, **kwargs) -> subprocess.Popen:
        return self.start(host, node_argv(node, *parameters), name or node, **kwargs)

    def probe(self, host: str, name: str, *flags: str, discovery: str = "SUBNET",
              peers: tuple[str, ...] = ()) -> "Probe":
        self.check()
        log = open(self.log_dir / f"{name}.stderr.log", "w")
        proc = subprocess.Popen(["ip", "netns", "exec", self.ns[host], sys.executable, str(PROBE), "--name", name,
                                 *flags], env=self.environment(discovery, peers), stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, stderr=log, text=True, cwd=ROOT)
        self.processes.append(proc)
        return Probe(proc, name)

    def stop_all(self) -> None:
        stop_processes(self.processes)
        self.processes.clear()


class Probe:
    """The test's end of a probe process: its events collected by a reader thread."""

    def __init__(self, proc: subprocess.Popen, name: str) -> None:
        self.proc, self.name = proc, name
        self.events: list[dict] = []
        self.lock = threading.Lock()
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()
        assert self.wait_for(lambda e: e["event"] == "ready", 60.0), f"probe {name} did not start"

    def _read(self) -> None:
        for line in self.proc.stdout:
            try:
                event = json.loads(line)
            except ValueError:
                continue
            with self.lock:
                self.events.append(event)

    def snapshot(self, kind: str | None = None, since: int = 0) -> list[dict]:
        with self.lock:
            return [e for e in self.events[since:] if kind is None or e["event"] == kind]

    def wait_for(self, condition, timeout: float, since: int = 0) -> dict | None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for event in self.snapshot(since=since):
                if condition(event):
                    return event
            if self.proc.poll() is not None:
                break
            time.sleep(0.02)
        return None

    def ask(self, command: dict, answer: str, timeout: float = 30.0) -> dict:
        start = len(self.snapshot())
        self.proc.stdin.write(json.dumps(command) + "\n")
        self.proc.stdin.flush()
        event = self.wait_for(lambda e: e["event"] == answer, timeout, since=start)
        assert event is not None, f"probe {self.name}: no {answer!r} answer to {command} in {timeout} s"
        return event


def namespaces_available() -> str | None:
    """None if network namespaces can be made here, else why not."""
    if sys.platform != "linux":
        return "network namespaces need Linux"
    if os.geteuid() != 0:
        return "network namespaces need root (ip netns add)"
    if shutil.which("ip") is None:
        return "the `ip` command (iproute2) is missing"
    name = f"cdprprobe{os.getpid()}"
    result = _ip("netns", "add", name, check=False)
    if result.returncode != 0:
        return f"`ip netns add` failed: {result.stderr.strip() or result.returncode}"
    _ip("netns", "del", name, check=False)
    return None

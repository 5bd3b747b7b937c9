"""Two hosts on one machine: two network namespaces joined by a network link (root only).

Each namespace has its own interfaces and loopback, so DDS traffic between processes in the two crosses
the link as it would cross a network between the robot's computer and a workstation; the link's byte
counters say how much crossed. The link is a veth pair (a cable), or a pair of TUN devices joined by a
relay process that delays and drops packets, and can keep multicast off the link: netem's job, which
this machine's kernel is built without, plus a network without multicast. The two-host test and
benchmark use it.
"""

from __future__ import annotations

import argparse
import ctypes
import fcntl
import json
import os
import random
import select
import shutil
import struct
import subprocess
import sys
import time
from collections import deque
from dataclasses import dataclass

HOSTS = ("robot", "workstation")
ADDRESSES = {"robot": "10.77.0.1", "workstation": "10.77.0.2"}  # private, and only inside the namespaces
CLONE_NEWNET = 0x40000000
TUNSETIFF = 0x400454CA
IFF_TUN, IFF_NO_PI = 0x0001, 0x1000
RELAY_QUEUE = 1000  # packets: a veth's txqueuelen and netem's default limit


class NamespaceError(RuntimeError):
    """The namespaces, link or shaping could not be set up (the reason is ip's or tc's message)."""


def unavailable_reason() -> str | None:
    """Why two namespaces cannot be made here, or None."""
    if shutil.which("ip") is None:
        return "iproute2's ip is not installed"
    if os.geteuid() != 0:
        return "creating network namespaces needs root"
    return None


def _run(*cmd: str) -> str:
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise NamespaceError(f"{' '.join(cmd)}: {done.stderr.strip()}")
    return done.stdout


@dataclass
class Link:
    """Namespaces <tag>_robot and <tag>_workstation joined by one link, removed again by close()."""

    tag: str

    def __post_init__(self) -> None:
        self.namespaces = {h: f"{self.tag}_{h}" for h in HOSTS}
        self.interfaces = {h: f"{self.tag[:12]}{h[0]}" for h in HOSTS}  # interface names: 15 characters at most

    def create(self) -> Link:
        try:
            for host in HOSTS:
                _run("ip", "netns", "add", self.namespaces[host])
            self.join()
            for host in HOSTS:
                ns, interface = self.namespaces[host], self.interfaces[host]
                _run("ip", "-n", ns, "addr", "add", f"{ADDRESSES[host]}/24", "dev", interface)
                _run("ip", "-n", ns, "link", "set", interface, "multicast", "on", "up")
                _run("ip", "-n", ns, "link", "set", "lo", "up")
                # DDS discovery multicasts (239.255.0.1): route them over the link as a host's default route would.
                _run("ip", "-n", ns, "route", "add", "224.0.0.0/4", "dev", interface)
        except NamespaceError:
            self.close()
            raise
        return self

    def join(self) -> None:
        """Make self.interfaces, one in each namespace, joined to each other."""
        raise NotImplementedError

    def prefix(self, host: str) -> tuple[str, ...]:
        """Command prefix that runs a program on one side."""
        return ("ip", "netns", "exec", self.namespaces[host])

    def bytes_crossed(self) -> int:
        """Bytes that have crossed the link so far, both directions (the robot side's counters)."""
        out = _run("ip", "-n", self.namespaces["robot"], "-j", "-s", "link", "show", "dev", self.interfaces["robot"])
        stats = json.loads(out)[0]["stats64"]
        return int(stats["rx"]["bytes"]) + int(stats["tx"]["bytes"])

    def close(self) -> None:
        """Remove both namespaces (and with them the link's interfaces); ones never made are skipped."""
        existing = {line.split()[0] for line in _run("ip", "netns", "list").splitlines() if line.strip()}
        for ns in self.namespaces.values():
            if ns in existing:
                _run("ip", "netns", "delete", ns)

    def __enter__(self) -> Link:
        return self.create()

    def __exit__(self, *_exc) -> None:
        self.close()


class VethLink(Link):
    """A veth pair: what a cable between two hosts looks like to DDS."""

    def join(self) -> None:
        try:
            _run("ip", "link", "add", self.interfaces["robot"], "type", "veth", "peer", "name",
                 self.interfaces["workstation"])
            for host in HOSTS:
                _run("ip", "link", "set", self.interfaces[host], "netns", self.namespaces[host])
        except NamespaceError:
            if os.path.exists(f"/sys/class/net/{self.interfaces['robot']}"):  # made but not moved
                _run("ip", "link", "delete", self.interfaces["robot"])
            raise


@dataclass
class RelayLink(Link):
    """Two TUN devices joined by a relay process (this module's main) that delays every packet by delay_ms
    and drops loss_percent of them, each direction, and every multicast packet unless multicast."""

    delay_ms: float = 0.0
    loss_percent: float = 0.0
    multicast: bool = True
    seed: int = 0

    def join(self) -> None:
        for host in HOSTS:
            ns, interface = self.namespaces[host], self.interfaces[host]
            _run("ip", "-n", ns, "tuntap", "add", "dev", interface, "mode", "tun")
            # A veth's queue (TUN's default of 500 drops a single 1 MB message's burst of 700 fragments).
            _run("ip", "-n", ns, "link", "set", "dev", interface, "txqueuelen", str(RELAY_QUEUE))
        ends = [x for host in HOSTS for x in (self.namespaces[host], self.interfaces[host])]
        self.relay = subprocess.Popen(
            [sys.executable, "-m", "snare_ros.netns", *ends, "--delay-ms", str(self.delay_ms),
             "--loss-percent", str(self.loss_percent), "--seed", str(self.seed),
             *([] if self.multicast else ["--no-multicast"])],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if self.relay.stdout.readline().strip() != "ready":
            raise NamespaceError(f"the link relay did not start: {self.relay.stderr.read()[-2000:]}")

    def close(self) -> None:
        relay = getattr(self, "relay", None)
        if relay is not None:
            relay.stdin.close()  # the relay's signal to stop
            relay.wait(10)
        super().close()


def _open_tun(namespace: str, interface: str) -> int:
    """A file descriptor on a TUN device of another network namespace (this thread moves there)."""
    ns = os.open(f"/var/run/netns/{namespace}", os.O_RDONLY)
    try:
        if ctypes.CDLL(None, use_errno=True).setns(ns, CLONE_NEWNET) != 0:
            raise OSError(ctypes.get_errno(), f"setns {namespace}")
    finally:
        os.close(ns)
    tun = os.open("/dev/net/tun", os.O_RDWR | os.O_NONBLOCK)
    fcntl.ioctl(tun, TUNSETIFF, struct.pack("16sH", interface.encode(), IFF_TUN | IFF_NO_PI))
    return tun


def is_multicast(packet: bytes) -> bool:
    """An IPv4 packet to 224.0.0.0/4."""
    return len(packet) >= 20 and packet[0] >> 4 == 4 and 224 <= packet[16] <= 239


def relay(ends: tuple[int, int], delay_s: float, loss: float, multicast: bool, rng: random.Random,
          parent: int) -> None:
    """Carry packets between two TUN devices, each delayed by delay_s, a share `loss` dropped (and multicast
    ones unless multicast), until the parent closes the pipe `parent`: a relay never outlives its link."""
    other = {ends[0]: ends[1], ends[1]: ends[0]}
    queues: dict[int, deque] = {fd: deque() for fd in ends}  # per output: (due, packet), in due order
    while True:
        now = time.monotonic()
        for fd, queue in queues.items():
            while queue and queue[0][0] <= now:
                try:
                    os.write(fd, queue.popleft()[1])
                except OSError:
                    pass  # a full device queue drops the packet, as a network would
        due = [q[0][0] for q in queues.values() if q]
        readable, _, _ = select.select([*ends, parent], [], [], max(0.0, min(due) - now) if due else 1.0)
        if parent in readable and not os.read(parent, 1):
            return
        for fd in (fd for fd in readable if fd != parent):
            due = time.monotonic() + delay_s
            for _ in range(RELAY_QUEUE):  # all that is waiting, up to a queue's worth
                try:
                    packet = os.read(fd, 65536)
                except BlockingIOError:
                    break
                if rng.random() >= loss and (multicast or not is_multicast(packet)):
                    queues[other[fd]].append((due, packet))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Relay packets between TUN devices in two namespaces.")
    parser.add_argument("namespace_a")
    parser.add_argument("interface_a")
    parser.add_argument("namespace_b")
    parser.add_argument("interface_b")
    parser.add_argument("--delay-ms", type=float, default=0.0)
    parser.add_argument("--loss-percent", type=float, default=0.0)
    parser.add_argument("--no-multicast", action="store_true", help="drop multicast packets")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    ends = (_open_tun(args.namespace_a, args.interface_a), _open_tun(args.namespace_b, args.interface_b))
    print("ready", flush=True)
    relay(ends, args.delay_ms / 1000, args.loss_percent / 100, not args.no_multicast, random.Random(args.seed),
          sys.stdin.fileno())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

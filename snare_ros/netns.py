"""Two hosts on one machine: two network namespaces joined by a veth pair (root only).

Each namespace has its own interfaces and loopback, so DDS traffic between processes in the two crosses
the veth link as it would cross a network between the robot's computer and a workstation; the link's
byte counters say how much crossed. The two-host test and benchmark use it.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from dataclasses import dataclass

HOSTS = ("robot", "workstation")
ADDRESSES = {"robot": "10.77.0.1", "workstation": "10.77.0.2"}  # private, and only inside the namespaces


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
class VethLink:
    """Namespaces <tag>_robot and <tag>_workstation joined by one veth pair, removed again by close()."""

    tag: str

    def __post_init__(self) -> None:
        self.namespaces = {h: f"{self.tag}_{h}" for h in HOSTS}
        self.interfaces = {h: f"{self.tag[:12]}{h[0]}" for h in HOSTS}  # interface names: 15 characters at most

    def create(self) -> VethLink:
        try:
            for host in HOSTS:
                _run("ip", "netns", "add", self.namespaces[host])
            _run("ip", "link", "add", self.interfaces["robot"], "type", "veth", "peer", "name",
                 self.interfaces["workstation"])
            for host in HOSTS:
                ns, interface = self.namespaces[host], self.interfaces[host]
                _run("ip", "link", "set", interface, "netns", ns)
                _run("ip", "-n", ns, "addr", "add", f"{ADDRESSES[host]}/24", "dev", interface)
                _run("ip", "-n", ns, "link", "set", interface, "up")
                _run("ip", "-n", ns, "link", "set", "lo", "up")
                # DDS discovery multicasts (239.255.0.1): route them over the link as a host's default route would.
                _run("ip", "-n", ns, "route", "add", "224.0.0.0/4", "dev", interface)
        except NamespaceError:
            self.close()
            raise
        return self

    def prefix(self, host: str) -> tuple[str, ...]:
        """Command prefix that runs a program on one side."""
        return ("ip", "netns", "exec", self.namespaces[host])

    def bytes_crossed(self) -> int:
        """Bytes that have crossed the link so far, both directions (the robot side's counters)."""
        out = _run("ip", "-n", self.namespaces["robot"], "-j", "-s", "link", "show", "dev", self.interfaces["robot"])
        stats = json.loads(out)[0]["stats64"]
        return int(stats["rx"]["bytes"]) + int(stats["tx"]["bytes"])

    def shape(self, delay_ms: float, loss_percent: float) -> None:
        """netem on both ends: each direction delayed by delay_ms and losing loss_percent of its packets."""
        for host in HOSTS:
            _run("tc", "-n", self.namespaces[host], "qdisc", "replace", "dev", self.interfaces[host], "root",
                 "netem", "delay", f"{delay_ms:g}ms", "loss", f"{loss_percent:g}%")

    def unshape(self) -> None:
        for host in HOSTS:
            _run("tc", "-n", self.namespaces[host], "qdisc", "del", "dev", self.interfaces[host], "root")

    def close(self) -> None:
        """Remove both namespaces (and with them the veth pair); ones that were never made are skipped."""
        existing = {line.split()[0] for line in _run("ip", "netns", "list").splitlines() if line.strip()}
        for ns in self.namespaces.values():
            if ns in existing:
                _run("ip", "netns", "delete", ns)
        if os.path.exists(f"/sys/class/net/{self.interfaces['robot']}"):  # made but never moved
            _run("ip", "link", "delete", self.interfaces["robot"])

    def __enter__(self) -> VethLink:
        return self.create()

    def __exit__(self, *_exc) -> None:
        self.close()

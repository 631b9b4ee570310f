"""A Ray cluster of simulated nodes on this machine, in a network namespace of its own that has only the
loopback interface, for the tests of `clsdp benchmark --executor ray`.

Told `--node-ip-address 127.0.0.1`, Ray still binds the machine's network address and listens on
every interface (ray 2.61); in a namespace with only `lo` (`unshare -n`, then `ip link set lo up`;
the tests run as root) it binds 127.0.0.1 alone, so no test traffic leaves the loopback address.
The head node is the namespace's first process (`ray start --head --block`); the worker nodes and
the drivers join it with `nsenter -t <head pid> -n`. Each node is one `ray start --block` process
with a temporary folder of its own and stops its Ray processes on SIGTERM (`stop`), so a test
stops its own cluster and nothing else (never `ray stop`, which stops every Ray on the machine).
The nodes and drivers share a token of their own (RAY_AUTH_TOKEN_PATH): nothing under ~/.ray is
read or written.
"""

from __future__ import annotations

import os
import secrets
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

PORT = 6379
"""The head's port: the namespace is the cluster's alone, so the default port is free."""
START_SECONDS = 120.0
READY = "block forever"
"""What `ray start --block` prints once its node is up."""


def _ray() -> str:
    return str(Path(sys.executable).parent / "ray")


class LoopbackCluster:
    """`nodes` Ray nodes of `cpus` CPUs each, in a loopback-only network namespace; start with `start()`."""

    def __init__(self, nodes: int = 2, cpus: int = 2) -> None:
        self.nodes, self.cpus = nodes, cpus
        self.folder = Path(tempfile.mkdtemp(prefix="rayt", dir="/tmp"))  # short: Ray's socket paths must fit 107 bytes
        token = self.folder / "token"
        token.write_text(secrets.token_hex(32))
        self.env = {**os.environ, "RAY_AUTH_TOKEN_PATH": str(token), "RAY_USAGE_STATS_ENABLED": "0"}
        self.processes: list[subprocess.Popen] = []

    @property
    def address(self) -> str:
        return f"127.0.0.1:{PORT}"

    def _node(self, argv: list[str], name: str) -> subprocess.Popen:
        log = self.folder / f"{name}.log"
        with open(log, "w") as out:
            process = subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=self.env)
        self.processes.append(process)
        deadline = time.monotonic() + START_SECONDS
        while READY not in log.read_text():
            if process.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"Ray node {name} did not start:\n{log.read_text()[-3000:]}")
            time.sleep(0.5)
        return process

    def start(self) -> LoopbackCluster:
        common = ["--block", "--num-cpus", str(self.cpus), "--object-store-memory", str(100 << 20),
                  "--disable-usage-stats"]
        head = [_ray(), "start", "--head", "--node-ip-address", "127.0.0.1", "--port", str(PORT),
                "--include-dashboard", "false", "--temp-dir", str(self.folder / "n0"), *common]
        self._node(["unshare", "-n", "--", "sh", "-c", 'ip link set lo up && exec "$@"', "sh", *head], "n0")
        for k in range(1, self.nodes):
            self._node(self.command([_ray(), "start", "--address", self.address, "--temp-dir", str(self.folder / f"n{k}"),
                                     *common]), f"n{k}")
        return self

    def command(self, argv: list[str]) -> list[str]:
        """`argv` run inside the cluster's network namespace."""
        return ["nsenter", "-t", str(self.processes[0].pid), "-n", "--", *argv]

    def run(self, argv: list[str], timeout: float) -> subprocess.CompletedProcess:
        """`argv` run to its end inside the cluster's network namespace, its output captured as text."""
        return subprocess.run(self.command(argv), env=self.env, capture_output=True, text=True, timeout=timeout)

    def popen(self, argv: list[str], **kwargs) -> subprocess.Popen:
        return subprocess.Popen(self.command(argv), env=self.env, **kwargs)

    def stop(self) -> None:
        """SIGTERM each node (the workers first), which stops its Ray processes; SIGKILL one that lingers."""
        for process in reversed(self.processes):
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
            try:
                process.wait(timeout=60)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        self.processes.clear()
        for _ in range(10):  # a node's last processes may still write their logs for a moment
            shutil.rmtree(self.folder, ignore_errors=True)
            if not self.folder.exists():
                break
            time.sleep(1)


def loopback_cluster(nodes: int = 2, cpus: int = 2) -> LoopbackCluster:
    """A started cluster, or a skipped test where Ray or a network namespace cannot be had."""
    pytest.importorskip("ray", reason="the `ray` extra is not installed (pip install -e '.[ray]')")
    probe = subprocess.run(["unshare", "-n", "--", "sh", "-c", "ip link set lo up"], capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"no network namespace here (`unshare -n` needs root): {probe.stderr.strip()}")
    cluster = LoopbackCluster(nodes, cpus)
    try:
        return cluster.start()
    except BaseException:
        cluster.stop()
        raise

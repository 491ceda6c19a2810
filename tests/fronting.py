"""``lagrangelab serve --workers N`` run for a test: real nginx in front of real workers.

:class:`Front` starts the supervisor as a child process on free loopback ports, with a
runtime folder and a SQLite attempts file of the test's own, and knows each worker's port
and pid. Without Debian's nginx (``LAGRANGELAB_NGINX`` names another binary, or a missing
one to see the suite without it) the tests that need it skip, with one loud line at the end
of the run (``conftest.py``).
"""

from __future__ import annotations

import os
import random
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

ROOT = Path(__file__).resolve().parents[1]
NGINX = Path(os.environ.get("LAGRANGELAB_NGINX", "/usr/sbin/nginx"))
NGINX_MISSING = (
    None if NGINX.is_file() and os.access(NGINX, os.X_OK) else f"nginx is not installed at {NGINX}"
)
needs_nginx = pytest.mark.skipif(NGINX_MISSING is not None, reason=NGINX_MISSING or "")
HANG = 120.0
"""Seconds any one wait may take before it fails: a hang guard, not a speed limit."""


def _free(port: int) -> bool:
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def free_ports(n: int) -> int:
    """A first port of ``n`` consecutive free loopback ports."""
    rng = random.Random()
    for _ in range(200):
        base = rng.randrange(20000, 60000)
        if all(_free(base + k) for k in range(n)):
            return base
    raise RuntimeError(f"no {n} consecutive free ports")


def until(ok, what: str, timeout: float = HANG):
    """Wait for ``ok()`` to be truthy (returns it); fails after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while True:
        value = ok()
        if value:
            return value
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


class Front:
    """The supervisor of ``serve --workers`` and its nginx, on free ports (module doc)."""

    def __init__(self, tmp: Path, workers: int = 2):
        base = free_ports(workers + 1)
        self.port, self.worker_ports = base, [base + 1 + k for k in range(workers)]
        self.base = f"http://127.0.0.1:{self.port}"
        self.runtime = tmp / "run"
        self.log_path = tmp / "supervisor.log"
        env = {
            **os.environ,
            "PYTHONPATH": str(ROOT / "server"),
            "LAGRANGELAB_DATABASE_URL": f"sqlite:///{tmp / 'attempts.sqlite'}",
            "LAGRANGELAB_EXPIRY": "120",
            "PYTHONUNBUFFERED": "1",
        }
        self._log = self.log_path.open("w")
        self.proc = subprocess.Popen(
            [
                sys.executable, "-m", "lagrangelab.cli", "serve", "--workers", str(workers),
                "--port", str(self.port), "--no-warm", "--runtime-dir", str(self.runtime),
                "--nginx", str(NGINX),
            ],
            cwd=ROOT, env=env, stdout=self._log, stderr=subprocess.STDOUT,
        )  # fmt: skip
        until(lambda: self.proc.poll() is not None or "workers ready" in self.log(), "workers")
        assert self.proc.poll() is None, self.log()

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")

    def pid(self, worker: str) -> int:
        return int((self.runtime / f"{worker}.pid").read_text())

    def answers(self, worker: str) -> bool:
        """Whether the worker itself (not through nginx) answers on its port."""
        port = self.worker_ports[int(worker[1:]) - 1]
        try:
            return httpx.get(f"http://127.0.0.1:{port}/api/sessions", timeout=2).is_success
        except httpx.HTTPError:
            return False

    def stop(self, sig: int = signal.SIGTERM) -> float:
        """Signal the supervisor and wait for it; the seconds until it exited."""
        if self.proc.poll() is not None:
            return 0.0
        t0 = time.monotonic()
        self.proc.send_signal(sig)
        try:
            self.proc.wait(timeout=HANG)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            raise
        finally:
            self._log.close()
        return time.monotonic() - t0


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie (exited, not yet reaped) is not alive
    stat = Path(f"/proc/{pid}/stat")
    return stat.exists() and stat.read_text().rsplit(")", 1)[1].split()[0] != "Z"

"""``lagrangelab serve --workers N``: N worker processes behind an nginx this process runs.

The supervisor is the parent of everything and runs no app itself:

* **workers**: N ``lagrangelab serve`` processes of the same app, each on its own
  127.0.0.1 port and with its own id in ``LAGRANGELAB_WORKER_ID`` (``w1``, ``w2``, …), which
  prefixes the ids of the sessions it holds (:mod:`lagrangelab.nginx` routes on it). Its pid
  is in ``{runtime_dir}/w1.pid``;
* **the front**: nginx with the config of :func:`~lagrangelab.nginx.nginx_config`, written to
  ``{runtime_dir}/nginx.conf``, in the foreground (``daemon off;``), with its pid file and
  temp folders in the runtime folder: never the system's nginx service. Without the
  ``nginx`` binary it stops at once and names the Debian package.

A worker that dies (``kill -9``, a crash) is started again on the same port with the same id
and logged; its sessions are gone (they were in its memory), and the pages that showed them
rebuild them on a live worker (``web/js/recovery.js``). A worker that keeps dying at start-up
is restarted with back-off (up to :data:`MAX_BACKOFF` s).

SIGTERM or SIGINT drains everything within :data:`DRAIN_SECONDS`: nginx stops accepting
(SIGQUIT: it finishes the requests it has), each worker stops listening, finishes the requests
in flight (a check that is running answers), closes its websockets with 1012 ("service
restart": the page says it is reconnecting), and exits; whatever is still running after that
is killed. The children are in their own process group (a terminal's Ctrl-C reaches only
the supervisor, which drains them in order) and get SIGTERM if the supervisor itself dies.
"""

from __future__ import annotations

import ctypes
import logging
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from .nginx import WorkerLayout

log = logging.getLogger(__name__)

__all__ = [
    "DRAIN_SECONDS",
    "NginxMissing",
    "Supervisor",
    "default_runtime_dir",
    "find_nginx",
]

DRAIN_SECONDS = 10.0
"""SIGTERM → everything exited, at most (then the rest is killed)."""
WORKER_GRACE = 6.0
"""Seconds a worker's requests in flight may take to finish once it drains (uvicorn's
``timeout_graceful_shutdown``); its shutdown (viewer, ticker, checkers) follows."""
MAX_BACKOFF = 10.0
INSTALL = (
    "`lagrangelab serve --workers` runs nginx in front of its workers. Install the Debian "
    "package `nginx` (sudo apt-get install nginx; its system service is not needed), or run "
    "one process with `lagrangelab serve`"
)
NGINX_CANDIDATES = ("/usr/sbin/nginx", "/usr/local/sbin/nginx", "/usr/local/nginx/sbin/nginx")


class NginxMissing(RuntimeError):
    """No nginx binary: the message says what to install."""


def find_nginx(explicit: str | None = None) -> Path:
    """The nginx binary: ``explicit``, else ``nginx`` on ``PATH``, else Debian's
    ``/usr/sbin/nginx`` (not on a user's ``PATH``)."""
    if explicit:
        path = Path(explicit)
        if path.is_file() and os.access(path, os.X_OK):
            return path
        raise NginxMissing(f"no nginx at {explicit}: {INSTALL}")
    found = shutil.which("nginx")
    if found:
        return Path(found)
    for candidate in NGINX_CANDIDATES:
        if os.access(candidate, os.X_OK):
            return Path(candidate)
    raise NginxMissing(f"nginx is not installed: {INSTALL}")


def default_runtime_dir(port: int) -> Path:
    """``$XDG_RUNTIME_DIR/lagrangelab-{port}``, else ``/tmp/lagrangelab-{uid}-{port}``."""
    xdg = os.environ.get("XDG_RUNTIME_DIR")
    if xdg and Path(xdg).is_dir():
        return Path(xdg) / f"lagrangelab-{port}"
    return Path("/tmp") / f"lagrangelab-{os.getuid()}-{port}"


def _die_with_parent() -> None:
    """In the child, before exec: SIGTERM when the supervisor dies (Linux's
    ``PR_SET_PDEATHSIG``), so that no worker outlives a killed supervisor."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # 1 = PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _answers(port: int) -> bool:
    """Whether something accepts connections on 127.0.0.1:``port`` (uvicorn listens only
    once the app's start-up has run)."""
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=0.2):
            return True
    except OSError:
        return False


@dataclass
class _Child:
    name: str
    argv: list[str]
    env: Mapping[str, str] | None = None
    port: int | None = None
    proc: subprocess.Popen | None = None
    started: float = 0.0
    ready: bool = False
    failures: int = 0
    """Deaths in a row before being ready (back-off)."""
    next_start: float = 0.0
    pid_file: Path | None = None
    restarts: int = 0

    def start(self) -> None:
        self.proc = subprocess.Popen(
            self.argv,
            env=None if self.env is None else dict(self.env),
            process_group=0,
            preexec_fn=_die_with_parent,
        )
        self.started = time.monotonic()
        self.ready = False
        if self.pid_file is not None:
            self.pid_file.write_text(f"{self.proc.pid}\n")

    @property
    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None


def _how(code: int | None) -> str:
    if code is None:
        return "is running"
    if code < 0:
        try:
            return f"was killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"was killed by signal {-code}"
    return f"exited with status {code}"


class Supervisor:
    """Runs the workers and nginx until SIGTERM/SIGINT (see the module doc).

    ``worker_argv(name, port)`` is a worker's command line, ``worker_env(name)`` its
    environment; ``nginx`` the binary (None: no front, for an nginx run by someone else).
    """

    def __init__(
        self,
        layout: WorkerLayout,
        *,
        runtime_dir: Path,
        config: str,
        worker_argv: Callable[[str, int], list[str]],
        worker_env: Callable[[str], Mapping[str, str]],
        nginx: Path | None,
    ):
        self.layout = layout
        self.runtime_dir = Path(runtime_dir)
        self.config = config
        self.workers = [
            _Child(
                name,
                worker_argv(name, port),
                worker_env(name),
                port=port,
                pid_file=self.runtime_dir / f"{name}.pid",
            )
            for name, port in zip(layout.names, layout.worker_ports, strict=True)
        ]
        self.nginx: _Child | None = None
        if nginx is not None:
            conf = self.runtime_dir / "nginx.conf"
            self.nginx = _Child(
                "nginx",
                [str(nginx), "-p", f"{self.runtime_dir}/", "-c", str(conf), "-e", "stderr"],
            )
        self._stop_signal: int | None = None

    # --- start --------------------------------------------------------------------------
    def _prepare(self) -> None:
        # readable by nginx's worker processes (they are `nobody` when it runs as root: it
        # makes its own temp folders in nginx-temp/ and gives them to that user)
        self.runtime_dir.mkdir(mode=0o755, parents=True, exist_ok=True)
        # the folder holds the config nginx runs (as root, maybe): in /tmp another user
        # could have made it first, to write that config
        st = self.runtime_dir.lstat()
        if self.runtime_dir.is_symlink() or st.st_uid != os.geteuid() or st.st_mode & 0o022:
            raise RuntimeError(
                f"the runtime folder {self.runtime_dir} must be this user's own, writable by "
                f"no one else (owner uid {st.st_uid}, mode {st.st_mode & 0o777:o}); "
                "remove it or name another with --runtime-dir"
            )
        (self.runtime_dir / "nginx-temp").mkdir(mode=0o755, exist_ok=True)
        (self.runtime_dir / "nginx.conf").write_text(self.config)

    def _check_nginx(self) -> None:
        assert self.nginx is not None
        test = subprocess.run(
            [*self.nginx.argv, "-t", "-q"], capture_output=True, text=True, timeout=30
        )
        if test.returncode != 0:
            raise RuntimeError(
                f"nginx refused {self.runtime_dir / 'nginx.conf'}: "
                + (test.stderr.strip() or test.stdout.strip())
            )

    def _on_signal(self, signum: int, frame: object) -> None:
        self._stop_signal = signum

    def run(self) -> int:
        """Start, watch and restart until a signal; then drain. The exit status: 0 after a
        signal, 1 when nginx could not start."""
        self._prepare()
        if self.nginx is not None:
            self._check_nginx()
        previous = {s: signal.signal(s, self._on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
        try:
            for w in self.workers:
                w.start()
                log.info("worker %s started (pid %d, 127.0.0.1:%d)", w.name, w.proc.pid, w.port)
            if self.nginx is not None:
                self.nginx.start()
            status = self._watch()
        finally:
            self.drain()
            for s, handler in previous.items():
                signal.signal(s, handler)
        return status

    # --- watch ----------------------------------------------------------------------------
    def _watch(self) -> int:
        announced = False
        while self._stop_signal is None:
            now = time.monotonic()
            if self.nginx is not None and not self.nginx.alive:
                code = self.nginx.proc.returncode if self.nginx.proc else None
                if now - self.nginx.started < 2.0:
                    log.error("nginx %s at start-up (its errors are above)", _how(code))
                    return 1
                log.warning("nginx %s; starting it again", _how(code))
                self.nginx.start()
            for w in self.workers:
                if w.alive:
                    if not w.ready and _answers(w.port):
                        w.ready = True
                        log.info("worker %s ready (pid %d)", w.name, w.proc.pid)
                    continue
                if w.next_start == 0.0:  # just noticed
                    lived = now - w.started
                    # one that dies before it is up would die again at once: back off
                    w.failures = 0 if w.ready else w.failures + 1
                    delay = min(MAX_BACKOFF, 0.25 * 2**w.failures) if w.failures else 0.0
                    w.next_start = now + delay
                    log.warning(
                        "worker %s (pid %d) %s after %.1f s; its sessions are lost; "
                        "restarting it%s",
                        w.name,
                        w.proc.pid if w.proc else -1,
                        _how(w.proc.returncode if w.proc else None),
                        lived,
                        f" in {delay:.1f} s" if delay else "",
                    )
                if now >= w.next_start:
                    w.next_start = 0.0
                    w.restarts += 1
                    w.start()
                    log.info("worker %s restarted (pid %d)", w.name, w.proc.pid)
            if not announced and all(w.ready for w in self.workers):
                announced = True
                where = f"http://{self.layout.host}:{self.layout.port}"
                front = f"nginx at {where}" if self.nginx is not None else "no front (nginx yours)"
                log.info("Lagrange Lab: %d workers ready, %s", len(self.workers), front)
            time.sleep(0.1)
        log.info("%s: draining", signal.Signals(self._stop_signal).name)
        return 0

    # --- drain ----------------------------------------------------------------------------
    def drain(self, timeout: float = DRAIN_SECONDS) -> float:
        """Stop everything (see the module doc); returns the seconds it took."""
        t0 = time.monotonic()
        children = [c for c in (self.nginx, *self.workers) if c is not None and c.alive]
        for c in children:
            assert c.proc is not None
            # nginx: SIGQUIT is its graceful stop; uvicorn: SIGTERM is
            sig = signal.SIGQUIT if c is self.nginx else signal.SIGTERM
            try:
                c.proc.send_signal(sig)
            except ProcessLookupError:
                pass
        deadline = t0 + timeout - 0.5
        for c in children:
            assert c.proc is not None
            try:
                c.proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                log.warning("%s (pid %d) did not stop in time: killed", c.name, c.proc.pid)
                c.proc.kill()
                c.proc.wait()
        for w in self.workers:
            if w.pid_file is not None:
                w.pid_file.unlink(missing_ok=True)
        took = time.monotonic() - t0
        if children:
            log.info("stopped %d processes in %.1f s", len(children), took)
        return took


def worker_command(
    name: str, port: int, *, extra: Sequence[str] = (), python: str | None = None
) -> list[str]:
    """A worker's command line: ``lagrangelab serve`` on 127.0.0.1:``port``."""
    return [
        python or sys.executable,
        "-m",
        "lagrangelab.cli",
        "serve",
        "--host",
        "127.0.0.1",
        "--port",
        str(port),
        *extra,
    ]

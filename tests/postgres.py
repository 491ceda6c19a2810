"""A throw-away PostgreSQL cluster for the tests: ``initdb`` and ``pg_ctl`` in a temporary
folder, listening on a unix socket there only (no TCP port, so nothing to collide with and
nothing another machine can reach), stopped and deleted at the end. Never a system service.

PostgreSQL refuses to run as root: as root (CI, this machine) the cluster's folder belongs to
``nobody`` and the binaries run as ``nobody`` (``runuser``); root reaches the socket all the
same. The binaries are found on ``PATH`` or in Debian's ``/usr/lib/postgresql/*/bin``
(``LAGRANGELAB_POSTGRES_BIN`` names another folder, or a missing one to see the suite
without PostgreSQL). The ``postgres_url`` fixture of ``conftest.py`` starts one per test
process.
"""

from __future__ import annotations

import os
import pwd
import shutil
import subprocess
import tempfile
from pathlib import Path

UNPRIVILEGED = "nobody"
PORT = 5432  # only names the socket file (.s.PGSQL.5432): there is no TCP listener


def postgres_bin() -> Path | None:
    """The folder of ``initdb``, ``pg_ctl`` and ``postgres``, or None."""
    named = os.environ.get("LAGRANGELAB_POSTGRES_BIN")
    if named:
        folder = Path(named)
        return folder if (folder / "initdb").is_file() else None
    on_path = shutil.which("initdb")
    if on_path:
        return Path(on_path).resolve().parent
    debian = sorted(
        Path("/usr/lib/postgresql").glob("*/bin/initdb"), key=lambda p: int(p.parts[-3])
    )
    return debian[-1].parent if debian else None


def postgres_missing() -> str | None:
    """Why the PostgreSQL tests cannot run here, or None when they can."""
    folder = postgres_bin()
    if folder is None:
        named = os.environ.get("LAGRANGELAB_POSTGRES_BIN")
        where = f"LAGRANGELAB_POSTGRES_BIN={named}" if named else "PATH, /usr/lib/postgresql"
        return f"PostgreSQL's initdb is not installed (looked in {where})"
    for tool in ("pg_ctl", "postgres"):
        if not (folder / tool).is_file():
            return f"PostgreSQL's {tool} is missing from {folder}"
    try:
        import psycopg  # noqa: F401
    except ImportError:
        return "the psycopg package is not installed (pip install 'lagrangelab[postgres]')"
    if os.geteuid() == 0 and shutil.which("runuser") is None:
        return "running as root and runuser is missing (PostgreSQL refuses to run as root)"
    return None


class Cluster:
    """One PostgreSQL server in a temporary folder (``with Cluster() as pg: pg.url``)."""

    def __init__(self) -> None:
        folder = postgres_bin()
        assert folder is not None, postgres_missing()
        self.bin = folder
        self.root = Path(tempfile.mkdtemp(prefix="lagrangelab-pg-"))
        self.data = self.root / "data"
        self.socket = self.root / "socket"
        self.log = self.root / "server.log"
        self.user = "lab"

    @property
    def url(self) -> str:
        """The URL of its ``postgres`` database, as an app would be given it."""
        return f"postgresql://{self.user}@/postgres?host={self.socket}&port={PORT}"

    def _run(self, *args: str) -> None:
        as_user = ["runuser", "-u", UNPRIVILEGED, "--"] if os.geteuid() == 0 else []
        done = subprocess.run(
            [*as_user, *args], capture_output=True, text=True, timeout=120, cwd=self.root
        )
        if done.returncode != 0:
            log = self.log.read_text() if self.log.exists() else ""
            raise RuntimeError(f"{args[0]} failed: {done.stdout}{done.stderr}{log}")

    def start(self) -> Cluster:
        self.socket.mkdir()
        if os.geteuid() == 0:
            user = pwd.getpwnam(UNPRIVILEGED)
            for path in (self.root, self.socket):
                os.chown(path, user.pw_uid, user.pw_gid)
        self._run(
            str(self.bin / "initdb"),
            "-D",
            str(self.data),
            "-U",
            self.user,
            "-A",
            "trust",  # only the socket in a 0700 folder reaches it
            "-E",
            "UTF8",
            "--no-sync",  # a throw-away cluster: no fsync
        )
        options = f"-k {self.socket} -c listen_addresses='' -p {PORT} -F -c max_connections=200"
        self._run(
            str(self.bin / "pg_ctl"), "-D", str(self.data), "-l", str(self.log),
            "-o", options, "-w", "-t", "60", "start",
        )  # fmt: skip
        return self

    def stop(self) -> None:
        try:
            if (self.data / "postmaster.pid").exists():
                self._run(str(self.bin / "pg_ctl"), "-D", str(self.data), "-m", "immediate", "stop")
        finally:
            shutil.rmtree(self.root, ignore_errors=True)

    def __enter__(self) -> Cluster:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

"""The one database of the app: what every worker shares (SQLAlchemy Core, schema by Alembic).

``LAGRANGELAB_DATABASE_URL`` names it (:class:`~lagrangelab.settings.Settings`); unset, it
is an SQLite file in the per-user data folder (:func:`default_database_url`) — ``make
serve`` needs no other service. PostgreSQL is the database of more than one worker
process or machine: ``postgresql://user:password@host/db`` is driven by psycopg 3 (the
``postgres`` extra: ``pip install 'lagrangelab[postgres]'``) without writing
``+psycopg``.

:func:`open_database` creates the engine and brings the schema to the newest revision of
``migrations/versions/`` before anyone uses it. Several workers may start at once: one
migrates while the others wait for it — a PostgreSQL advisory lock (taken on the
connection that migrates, so it ends with it even if the process dies), or for SQLite an
exclusive ``flock`` of the database file (independent of SQLite's own ``fcntl`` locks on
Linux). A file made before the migrations existed (the ``attempts`` table without an
``alembic_version``) is stamped with the first revision, whose schema it has, and then
upgraded: no row is lost.

The tables: ``attempts`` (:mod:`lagrangelab.exercises.attempts`) and ``token_failures``
(:mod:`.throttle`, the instructor token's throttle, shared by every worker).

Adding a column is one new file in ``migrations/versions/`` (``down_revision`` = the
newest one; ``op.add_column("attempts", sa.Column("variant", sa.String(40),
nullable=False, server_default=""))`` — a ``NOT NULL`` column needs a ``server_default``
for the rows already there), plus the column in the table's definition in the code;
``tests/test_database.py`` fails when the two differ.

An SQLite file holds students' names and answers: its folder is made (or narrowed to)
0700 and the file 0600 before SQLite opens it; SQLite gives the ``-wal`` and ``-shm``
files the database file's own permissions (existing ones are narrowed on open).

>>> engine = open_database("sqlite://")
>>> schema_revision(engine) == head_revision()
True
>>> engine.dispose()
"""

from __future__ import annotations

import contextlib
import fcntl
import logging
import os
import stat
from collections.abc import Iterator, Mapping
from pathlib import Path

import sqlalchemy as sa
from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy.pool import StaticPool

__all__ = [
    "FIRST_REVISION",
    "MIGRATIONS",
    "DatabaseError",
    "default_database_url",
    "engine_url",
    "head_revision",
    "migrate",
    "open_database",
    "ping",
    "schema_revision",
]

log = logging.getLogger(__name__)

MIGRATIONS = Path(__file__).resolve().parent / "migrations"
"""Alembic's script folder (``env.py``, ``versions/``), shipped inside the package."""

FIRST_REVISION = "0001"
"""The revision whose schema a database made before the migrations has (the attempts)."""

ADVISORY_LOCK = 0x4C61_6772  # "Lagr": any constant every worker of the app agrees on
"""The key of the PostgreSQL advisory lock the migrations are run under."""

LEGACY_TABLES = ("attempts",)
"""Tables of the schema of :data:`FIRST_REVISION`, created before Alembic by the code."""


class DatabaseError(RuntimeError):
    """The database cannot be used as configured (a missing driver, a bad URL)."""


def default_database_url(env: Mapping[str, str] | None = None) -> str:
    """``$LAGRANGELAB_DATABASE_URL`` (or the deprecated ``$LAGRANGELAB_ATTEMPTS_URL``) if
    set, else ``sqlite:///…/lagrangelab/attempts.sqlite`` in the per-user data folder —
    not the cache folder: deleting a cache must not delete a course's attempts.

    >>> default_database_url({"XDG_DATA_HOME": "/srv/data"})
    'sqlite:////srv/data/lagrangelab/attempts.sqlite'
    >>> default_database_url({"LAGRANGELAB_ATTEMPTS_URL": "sqlite://"})
    'sqlite://'
    """
    env = os.environ if env is None else env
    for name in ("LAGRANGELAB_DATABASE_URL", "LAGRANGELAB_ATTEMPTS_URL"):
        if env.get(name, "").strip():
            return env[name].strip()
    root = Path(env.get("XDG_DATA_HOME") or Path.home() / ".local" / "share")
    return f"sqlite:///{root / 'lagrangelab' / 'attempts.sqlite'}"


def engine_url(url: str) -> sa.URL:
    """The SQLAlchemy URL of ``url``: ``postgresql://`` (and Heroku's ``postgres://``)
    mean psycopg 3, not SQLAlchemy's default psycopg2.

    >>> engine_url("postgresql://lab@db.example.edu/lab").drivername
    'postgresql+psycopg'
    >>> engine_url("postgres://lab@db/lab").drivername, engine_url("sqlite://").drivername
    ('postgresql+psycopg', 'sqlite')
    """
    try:
        parsed = sa.make_url(url)
    except sa.exc.ArgumentError as exc:
        raise DatabaseError(f"not a database URL: {_hidden(url)!r} ({exc})") from None
    if parsed.drivername in ("postgresql", "postgres"):
        parsed = parsed.set(drivername="postgresql+psycopg")
    return parsed


def _hidden(url: str) -> str:
    try:
        return sa.make_url(url).render_as_string(hide_password=True)
    except sa.exc.ArgumentError:
        return "<unreadable URL>"


def open_database(url: str) -> sa.Engine:
    """An engine on ``url`` whose schema is the newest (:func:`migrate`)."""
    engine = _engine(engine_url(url))
    try:
        migrate(engine)
    except BaseException:
        engine.dispose()
        raise
    return engine


def _engine(url: sa.URL) -> sa.Engine:
    if url.get_backend_name() != "sqlite":
        shown = url.render_as_string(hide_password=True)
        try:
            return sa.create_engine(url, pool_pre_ping=True)
        except ModuleNotFoundError as exc:
            raise DatabaseError(
                f"the driver of {shown} is not installed ({exc.name}); for PostgreSQL: "
                "pip install 'lagrangelab[postgres]'"
            ) from None
        except sa.exc.NoSuchModuleError:
            raise DatabaseError(
                f"{shown}: not a database SQLAlchemy knows (postgresql://… or sqlite:///…)"
            ) from None
    if url.database in (None, "", ":memory:"):
        # One connection shared by every thread, or each thread would see its own empty DB.
        return sa.create_engine(
            url, poolclass=StaticPool, connect_args={"check_same_thread": False}
        )
    _private_file(Path(url.database).expanduser())
    engine = sa.create_engine(url, connect_args={"timeout": 10})

    @sa.event.listens_for(engine, "connect")
    def _wal(dbapi_conn, _record):  # readers (the instructor view) never block the writers
        cur = dbapi_conn.cursor()
        cur.execute("PRAGMA journal_mode=WAL")
        cur.close()

    return engine


def _private_file(path: Path) -> None:
    """Make ``path``'s folder 0700 and the file (and SQLite's ``-wal``/``-shm``, if any)
    0600, creating the folder and an empty file when missing."""
    folder = path.parent
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    if stat.S_IMODE(folder.stat().st_mode) & 0o077:
        folder.chmod(0o700)
    fd = os.open(path, os.O_CREAT | os.O_RDWR, 0o600)  # SQLite takes an empty file as new
    os.close(fd)
    for p in (path, path.with_name(path.name + "-wal"), path.with_name(path.name + "-shm")):
        if p.exists() and stat.S_IMODE(p.stat().st_mode) & 0o077:
            p.chmod(0o600)


# --- migrations ------------------------------------------------------------------------------
def _config(connection: sa.Connection | None = None) -> Config:
    """Alembic's configuration without an ``alembic.ini``: the script folder of the
    package, and the connection to migrate (``env.py`` takes it from ``attributes``)."""
    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    cfg.attributes["connection"] = connection
    return cfg


def head_revision() -> str:
    """The newest revision of ``migrations/versions/``."""
    head = ScriptDirectory.from_config(_config()).get_current_head()
    assert head is not None, f"no migrations in {MIGRATIONS}"
    return head


def schema_revision(engine: sa.Engine) -> str | None:
    """The revision the database is at (None: never migrated)."""
    with engine.connect() as conn:
        return MigrationContext.configure(conn).get_current_revision()


def migrate(engine: sa.Engine) -> None:
    """Bring the schema to :func:`head_revision`, one process at a time (module doc)."""
    with engine.connect() as conn, _migration_lock(engine, conn):
        current = MigrationContext.configure(conn).get_current_revision()
        if current is None:
            tables = set(sa.inspect(conn).get_table_names())
            if set(LEGACY_TABLES) <= tables:
                log.info("database made before migrations: stamped %s", FIRST_REVISION)
                command.stamp(_config(conn), FIRST_REVISION)
                current = FIRST_REVISION
        if current != head_revision():
            log.info("migrating the database from %s to %s", current or "empty", head_revision())
            command.upgrade(_config(conn), "head")
        conn.commit()


@contextlib.contextmanager
def _migration_lock(engine: sa.Engine, conn: sa.Connection) -> Iterator[None]:
    """Held while one process migrates; the others wait here, then find nothing to do."""
    url = engine.url
    if url.get_backend_name() == "postgresql":
        conn.execute(sa.text("SELECT pg_advisory_lock(:key)"), {"key": ADVISORY_LOCK})
        conn.commit()  # the lock is the session's, not the transaction's
        try:
            yield
        finally:
            conn.rollback()  # a failed migration leaves the transaction aborted
            conn.execute(sa.text("SELECT pg_advisory_unlock(:key)"), {"key": ADVISORY_LOCK})
            conn.commit()
    elif url.get_backend_name() == "sqlite" and url.database not in (None, "", ":memory:"):
        fd = os.open(Path(url.database).expanduser(), os.O_RDWR)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            yield
        finally:
            os.close(fd)  # closing the file releases the lock
    else:  # one in-memory database per process: no one to wait for
        yield


def ping(engine: sa.Engine) -> None:
    """``SELECT 1`` on the database; raises when it cannot be reached."""
    with engine.connect() as conn:
        conn.execute(sa.text("SELECT 1"))

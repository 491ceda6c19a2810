"""The database every worker shares (lagrangelab.database): its migrations on SQLite and on
a real PostgreSQL, a file made before the migrations kept row for row, workers starting
together, the attempts on PostgreSQL, 50 answers at once stored exactly once, and the old
name of the setting."""

from __future__ import annotations

import concurrent.futures
import os
import sqlite3
import subprocess
import sys
import threading
from datetime import UTC, datetime
from pathlib import Path

import httpx
import pytest
import sqlalchemy as sa
import uvicorn
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from fastapi.testclient import TestClient

from lagrangelab.app import Settings, create_app
from lagrangelab.database import (
    FIRST_REVISION,
    DatabaseError,
    engine_url,
    head_revision,
    open_database,
    schema_revision,
    throttle,
)
from lagrangelab.exercises.attempts import AttemptStore
from lagrangelab.exercises.attempts import metadata as attempts_metadata
from lagrangelab.settings import SettingsError
from limits import NO_CLIENT_LIMITS
from test_exercise_api import FakeCourse

LEGACY_SCHEMA = """
CREATE TABLE attempts (
    id INTEGER NOT NULL,
    created_at DATETIME NOT NULL,
    exercise_id VARCHAR(200) NOT NULL,
    student VARCHAR(100) NOT NULL,
    answer TEXT NOT NULL,
    format VARCHAR(10) NOT NULL,
    status VARCHAR(16) NOT NULL,
    score FLOAT NOT NULL,
    diagnosis VARCHAR(40) NOT NULL,
    feedback TEXT NOT NULL,
    PRIMARY KEY (id)
);
CREATE INDEX ix_attempts_exercise_id ON attempts (exercise_id);
"""
"""What ``metadata.create_all`` wrote into a new SQLite file before the migrations (main at
2f80879, read back from ``sqlite_master``): frozen here, since the code's table moves on."""

REPLY = {"status": "incorrect", "score": 0.0, "feedback": "Check the sign.", "diagnosis": "sign"}


def _differences(engine: sa.Engine) -> list:
    with engine.connect() as conn:
        # every table of the code, against what the migrations made
        return compare_metadata(
            MigrationContext.configure(conn), [attempts_metadata, throttle.metadata]
        )


@pytest.fixture
def pg_engine(postgres_url):
    """A fresh database of the test cluster for one test (dropped after)."""
    name = f"t{threading.get_ident() % 10**8}_{datetime.now(UTC).strftime('%H%M%S%f')}"
    admin = sa.create_engine(engine_url(postgres_url), isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(sa.text(f'CREATE DATABASE "{name}"'))
    url = engine_url(postgres_url).set(database=name)
    yield url.render_as_string(hide_password=False)
    with admin.connect() as conn:
        conn.execute(sa.text(f'DROP DATABASE "{name}" WITH (FORCE)'))
    admin.dispose()


# --- migrations --------------------------------------------------------------------------------
def test_the_migrations_build_the_tables_the_code_uses_on_sqlite(tmp_path):
    engine = open_database(f"sqlite:///{tmp_path}/lab.sqlite")
    assert schema_revision(engine) == head_revision()
    assert _differences(engine) == []  # a column added to the code needs its migration
    engine.dispose()


def test_the_migrations_build_the_tables_the_code_uses_on_postgresql(pg_engine):
    engine = open_database(pg_engine)
    assert engine.dialect.name == "postgresql" and engine.dialect.driver == "psycopg"
    assert schema_revision(engine) == head_revision()
    assert _differences(engine) == []
    engine.dispose()


def test_migrating_twice_changes_nothing(tmp_path):
    url = f"sqlite:///{tmp_path}/lab.sqlite"
    AttemptStore(url).record("pend-v", "ada", "m", REPLY)
    store = AttemptStore(url)  # a second start: nothing to migrate, nothing lost
    assert store.count() == 1 and schema_revision(store.engine) == head_revision()
    store.close()


def test_a_file_made_before_the_migrations_is_stamped_and_keeps_its_rows(tmp_path):
    path = tmp_path / "attempts.sqlite"
    with sqlite3.connect(path) as db:
        db.executescript(LEGACY_SCHEMA)
        db.executemany(
            "INSERT INTO attempts (created_at, exercise_id, student, answer, format, status, "
            "score, diagnosis, feedback) VALUES (?, ?, ?, ?, 'text', ?, ?, '', '')",
            [
                ("2026-12-01 09:00:00.000000", "pend-v", "ada", "m g l", "incorrect", 0.0),
                ("2026-12-01 09:01:00.000000", "pend-v", "ada", "m g l cos(theta)", "correct", 1),
            ],
        )
    store = AttemptStore(f"sqlite:///{path}")
    assert store.count() == 2
    engine = store.engine
    assert schema_revision(engine) == head_revision()
    with engine.connect() as conn:
        stamped = MigrationContext.configure(conn)
        assert stamped.get_current_revision() == head_revision()
    assert _differences(engine) == []
    (row,) = store.summary()
    assert (row["attempts"], row["correct"], row["solved_by"]) == (2, 1, 1)
    store.record("pend-v", "bob", "m", REPLY)
    assert store.count() == 3
    store.close()


def test_an_empty_database_gets_the_first_revision_run_not_stamped(tmp_path):
    # the stamp is only for a database that has the first revision's tables
    path = tmp_path / "other.sqlite"
    with sqlite3.connect(path) as db:
        db.execute("CREATE TABLE notes (id INTEGER PRIMARY KEY)")
    engine = open_database(f"sqlite:///{path}")
    assert FIRST_REVISION <= schema_revision(engine) == head_revision()
    assert "attempts" in sa.inspect(engine).get_table_names()
    engine.dispose()


WORKER = """
import sys, time
from pathlib import Path
from lagrangelab.database import open_database, schema_revision
go = Path(sys.argv[2])
while not go.exists():  # imported: now wait for the others, to start at the same moment
    time.sleep(0.01)
engine = open_database(sys.argv[1])  # what every worker does at start-up
print(schema_revision(engine))
"""


@pytest.mark.slow  # four Python processes start (~2 s of CPU each)
@pytest.mark.parametrize("backend", ["sqlite", "postgresql"])
def test_workers_starting_together_migrate_once(backend, tmp_path, request):
    url = (
        f"sqlite:///{tmp_path}/lab.sqlite"
        if backend == "sqlite"
        else request.getfixturevalue("pg_engine")
    )
    go = tmp_path / "go"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    workers = [
        subprocess.Popen(
            [sys.executable, "-c", WORKER, url, str(go)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        for _ in range(4)
    ]
    go.touch()
    outputs = [w.communicate(timeout=300) for w in workers]
    assert [w.returncode for w in workers] == [0] * 4, outputs
    assert [out.strip() for out, _ in outputs] == [head_revision()] * 4
    engine = open_database(url)
    with engine.connect() as conn:
        assert conn.execute(sa.text("SELECT count(*) FROM alembic_version")).scalar() == 1
    engine.dispose()


# --- the attempts on PostgreSQL ---------------------------------------------------------------
def test_the_attempts_round_trip_through_postgresql(pg_engine):
    store = AttemptStore(pg_engine)
    when = datetime(2026, 12, 24, 9, 30, tzinfo=UTC)
    store.record("pend-v", "ada", "=m g l", REPLY, when=when)
    store.record("pend-v", "ada", "m g l cos(theta)", {"status": "correct", "score": 1.0})
    store.record("pend-eq", "anon-0123456789abcdef", "m = m", REPLY, fmt="latex")
    assert store.count() == 3
    rows = {r["exercise_id"]: r for r in store.summary()}
    assert (rows["pend-v"]["attempts"], rows["pend-v"]["success_rate"]) == (2, 0.5)
    assert rows["pend-v"]["common_feedback"] == [{"feedback": "Check the sign.", "count": 1}]
    assert rows["pend-eq"]["students"] == 1 and rows["pend-eq"]["solved_by"] == 0
    lines = "".join(store.csv_lines()).splitlines()
    assert lines[1].startswith("2026-12-24T09:30:00+00:00,pend-v,ada (unverified),incorrect")
    assert lines[1].endswith(",'=m g l,text,")  # a formula-looking answer is defused (no variant)
    assert lines[3].split(",")[2] == "anon-0123456789abcdef" and lines[3].endswith(",latex,")
    store.close()


def test_fifty_answers_at_once_are_stored_in_postgresql_exactly_once(pg_engine):
    settings = Settings(
        warm=False,
        viewer=False,
        database_url=pg_engine,
        check_workers=2,
        check_timeout=30.0,  # a queue of 50 on two checkers never times out, however slow
        **NO_CLIENT_LIMITS,
    )
    app = create_app(settings)
    app.state.course = FakeCourse()
    server = uvicorn.Server(uvicorn.Config(app, port=0, log_level="warning", lifespan="on"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        while not server.started:
            assert thread.is_alive(), "uvicorn did not start"
            thread.join(0.05)
        port = server.servers[0].sockets[0].getsockname()[1]
        answers = {f"student-{k:02d}": f"m g l cos(theta) + {k}" for k in range(50)}

        def submit(student: str) -> int:
            with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=300) as client:
                r = client.post(
                    "/api/exercises/pend-v/check",
                    json={"answer": answers[student], "student": student},
                )
                expected = "correct" if student == "student-00" else "incorrect"  # + 0
                assert r.json()["status"] == expected, r.text
                return r.status_code

        with concurrent.futures.ThreadPoolExecutor(50) as pool:
            codes = list(pool.map(submit, answers))
        assert codes == [200] * 50
        # committed before each answer: nothing to wait for
        engine = sa.create_engine(engine_url(pg_engine))
        with engine.connect() as conn:
            rows = conn.execute(sa.text("SELECT student, answer FROM attempts")).all()
        engine.dispose()
        assert sorted(rows) == sorted(answers.items())
        text = httpx.get(f"http://127.0.0.1:{port}/metrics").text
        assert "lagrangelab_attempts_stored_total 50.0" in text
    finally:
        server.should_exit = True
        thread.join(30)


# --- the setting -------------------------------------------------------------------------------
def test_the_old_name_of_the_setting_still_names_the_database(tmp_path):
    url = f"sqlite:///{tmp_path}/old-name.sqlite"
    settings = Settings.from_env({"LAGRANGELAB_ATTEMPTS_URL": url})
    assert settings.database == url and settings.database_url is None
    app = create_app(settings)
    assert app.state.attempts.url == url
    app.state.attempts.record("pend-v", "ada", "m", REPLY)
    assert AttemptStore(url).count() == 1
    new = Settings.from_env({"LAGRANGELAB_DATABASE_URL": url, "LAGRANGELAB_ATTEMPTS_URL": url})
    assert new.database == url  # both, the same: fine


def test_two_different_databases_are_a_settings_error():
    with pytest.raises(SettingsError, match="LAGRANGELAB_DATABASE_URL and LAGRANGELAB_ATTEMPTS"):
        Settings.from_env(
            {
                "LAGRANGELAB_DATABASE_URL": "postgresql://lab@db/lab",
                "LAGRANGELAB_ATTEMPTS_URL": "sqlite:///old.sqlite",
            }
        )


def test_the_url_keeps_its_password_out_of_the_settings_repr():
    s = Settings.from_env({"LAGRANGELAB_DATABASE_URL": "postgresql://lab:hunter2@db/lab"})
    assert s.database == "postgresql://lab:hunter2@db/lab" and "hunter2" not in repr(s)


def test_a_bad_url_says_so_without_its_password():
    with pytest.raises(DatabaseError) as err:
        open_database("nonsense://lab:hunter2@db")
    assert "hunter2" not in str(err.value)


def test_without_postgresql_its_tests_skip_with_one_loud_line(tmp_path):
    env = {**os.environ, "LAGRANGELAB_POSTGRES_BIN": str(tmp_path / "no-postgresql")}
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-p",
            "no:cacheprovider",
            "-p",
            "no:xdist",
            "-q",
            "tests/test_database.py::test_the_attempts_round_trip_through_postgresql",
        ],
        cwd=Path(__file__).resolve().parents[1],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    out = run.stdout + run.stderr
    assert run.returncode == 0, out
    assert "1 skipped" in out and "error" not in out.lower(), out
    loud = [line for line in out.splitlines() if line.startswith("SKIPPED 1 POSTGRESQL TESTS")]
    assert len(loud) == 1, out
    assert "apt-get install postgresql" in loud[0] and "initdb is not installed" in loud[0]


def test_wrong_instructor_tokens_are_counted_across_workers(tmp_path):
    # two workers (two apps) on one database: the throttle is the database's, not theirs
    url = f"sqlite:///{tmp_path}/shared.sqlite"
    settings = Settings(
        warm=False,
        viewer=False,
        database_url=url,
        instructor_token="right-token-0123456789",
        token_failures=4,
        token_window=600.0,
    )
    one, two = TestClient(create_app(settings)), TestClient(create_app(settings))
    codes = [
        worker.get("/api/instructor/summary", headers={"Authorization": f"Bearer guess{i}"})
        for i, worker in enumerate([one, two, one, two, one, two])
    ]
    assert [r.status_code for r in codes] == [401, 401, 401, 401, 429, 429]
    assert int(codes[-1].headers["Retry-After"]) > 500  # till the first guess leaves the window
    right = {"Authorization": "Bearer right-token-0123456789"}
    assert two.get("/api/instructor/summary", headers=right).status_code == 429
    other = Settings(**{**settings.model_dump(), "database_url": f"sqlite:///{tmp_path}/b.sqlite"})
    assert (
        TestClient(create_app(other)).get("/api/instructor/summary", headers=right).status_code
        == 200
    )


def test_the_token_failures_round_trip_through_postgresql(pg_engine):
    log = throttle.FailureLog(open_database(pg_engine))
    for s in range(3):
        log.record("203.0.113.7", now=1000.0 + s)
    assert log.wait("203.0.113.7", limit=3, window=60.0, now=1010.0) == 50.0
    assert log.wait("203.0.113.7", limit=4, window=60.0, now=1010.0) is None
    assert log.wait("203.0.113.8", limit=1, window=60.0, now=1010.0) is None
    log.engine.dispose()

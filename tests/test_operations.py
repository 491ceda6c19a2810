"""What an operator sees (issue 18): ``/healthz``, ``/readyz`` (503 with the reason when the
derivations are not warm or the database is away), ``/metrics`` for Prometheus, and one JSON
object per log line when ``LAGRANGELAB_LOG_FORMAT=json``, access lines with the request id."""

from __future__ import annotations

import io
import json
import logging
import threading
import time

import pytest
from fastapi.testclient import TestClient

from lagrangelab.api.access_log import ACCESS_LOGGER, JsonFormatter, configure_logging
from lagrangelab.api.services import health
from lagrangelab.app import Settings, create_app
from limits import NO_CLIENT_LIMITS
from test_exercise_api import FakeCourse

DOWN = "postgresql://lab@/lab?host=/nonexistent/socket-folder"
"""A PostgreSQL that is not there (its socket folder does not exist)."""


def make_app(**overrides):
    settings = {"warm": False, "viewer": False, "database_url": "sqlite://", **overrides}
    app = create_app(Settings(**{**NO_CLIENT_LIMITS, "check_timeout": 30.0, **settings}))
    app.state.course = FakeCourse()
    return app


# --- probes ------------------------------------------------------------------------------------
def test_healthz_says_the_process_is_alive():
    with TestClient(make_app()) as c:
        r = c.get("/healthz")
    assert r.status_code == 200, r.text
    assert r.json() == {"status": "ok"}


def test_readyz_is_ready_with_a_database_and_no_warm_up_asked():
    with TestClient(make_app()) as c:
        r = c.get("/readyz")
    assert r.status_code == 200, r.text
    assert r.json() == {"status": "ready"}
    assert r.headers["cache-control"] == "no-store"


def test_readyz_waits_for_the_warm_up():
    app = make_app(warm=True)
    c = TestClient(app)  # no lifespan: the warm-up thread never starts
    r = c.get("/readyz")
    assert r.status_code == 503, r.text
    assert r.json() == {
        "status": "not ready",
        "reasons": ["the built-in derivations are still being derived (warm-up)"],
    }
    app.state.warmed.set()  # what the warm-up does when every system is derived
    assert c.get("/readyz").status_code == 200


def test_readyz_names_a_database_it_cannot_reach_and_the_app_still_starts(caplog):
    with TestClient(make_app(database_url=DOWN)) as c:  # the start-up migration fails: logged
        assert c.get("/healthz").status_code == 200
        r = c.get("/readyz")
    assert r.status_code == 503, r.text
    (reason,) = r.json()["reasons"]
    assert reason.startswith("the database cannot be reached: OperationalError"), reason
    assert any("database cannot be opened" in m for m in caplog.messages)


def test_a_check_is_answered_when_its_attempt_cannot_be_stored():
    with TestClient(make_app(database_url=DOWN)) as c:
        r = c.post("/api/exercises/pend-v/check", json={"answer": "m", "student": "ada"})
        assert r.status_code == 200 and r.json()["status"] == "incorrect", r.text
        metrics = _metrics(c)
    assert metrics["lagrangelab_attempts_failed_total"] == 1
    assert metrics["lagrangelab_attempts_stored_total"] == 0


def test_the_probes_are_not_in_the_pages_api_schema():
    paths = make_app().openapi()["paths"]
    assert not {"/healthz", "/readyz", "/metrics"} & set(paths)


# --- metrics -----------------------------------------------------------------------------------
def _metrics(c) -> dict[str, float]:
    r = c.get("/metrics")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/plain"), r.text
    values = {}
    for line in r.text.splitlines():
        if line and not line.startswith("#"):
            name, _, value = line.rpartition(" ")
            values[name] = float(value)
    return values


def test_metrics_count_sessions_ticks_checks_and_stored_attempts():
    with TestClient(make_app()) as c:
        before = _metrics(c)
        for name in (
            "lagrangelab_live_sessions",
            'lagrangelab_tick_seconds{quantile="0.5"}',
            'lagrangelab_tick_seconds{quantile="0.95"}',
            "lagrangelab_frames_total",
            "lagrangelab_late_frames_total",
            "lagrangelab_late_frame_fraction",
            "lagrangelab_check_queue_depth",
            "lagrangelab_check_seconds_count",
            "lagrangelab_attempts_stored_total",
            "lagrangelab_attempts_failed_total",
            "process_cpu_seconds_total",
        ):
            assert name in before, name
        assert before["lagrangelab_live_sessions"] == 0
        assert before["lagrangelab_check_seconds_count"] == 0
        r = c.post("/api/sessions", json={"system": "falling_mass"})
        assert r.status_code == 201, r.text
        for answer in ("m g l cos(theta)", "m g l"):
            r = c.post("/api/exercises/pend-v/check", json={"answer": answer, "student": "ada"})
            assert r.status_code == 200, r.text
        while _metrics(c)["lagrangelab_frames_total"] < 2:  # the ticker steps the session
            time.sleep(0.02)
        after = _metrics(c)
    assert after["lagrangelab_live_sessions"] == 1
    assert after["lagrangelab_check_seconds_count"] == 2
    assert after["lagrangelab_check_seconds_sum"] > 0
    assert after["lagrangelab_attempts_stored_total"] == 2
    assert after['lagrangelab_tick_seconds{quantile="0.95"}'] > 0
    assert (
        after['lagrangelab_tick_seconds{quantile="0.95"}']
        >= after['lagrangelab_tick_seconds{quantile="0.5"}']
    )
    assert 0 <= after["lagrangelab_late_frame_fraction"] <= 1


def test_each_app_has_its_own_registry():
    # two apps in one process (tests, notebooks) count apart; no global registry clashes
    with TestClient(make_app()) as a, TestClient(make_app()) as b:
        a.post("/api/exercises/pend-v/check", json={"answer": "m", "student": "ada"})
        assert _metrics(a)["lagrangelab_check_seconds_count"] == 1
        assert _metrics(b)["lagrangelab_check_seconds_count"] == 0


# --- logs --------------------------------------------------------------------------------------
@pytest.fixture
def json_lines():
    """The JSON lines the app's loggers write while the test runs."""
    stream = io.StringIO()
    handler = logging.StreamHandler(stream)
    handler.setFormatter(JsonFormatter())
    root = logging.getLogger()
    old_level = root.level
    root.addHandler(handler)
    root.setLevel(logging.INFO)
    try:
        yield lambda: [json.loads(line) for line in stream.getvalue().splitlines()]
    finally:
        root.removeHandler(handler)
        root.setLevel(old_level)


def test_json_logs_have_an_access_line_per_request_with_its_id(json_lines):
    with TestClient(make_app(log_format="json")) as c:
        r = c.get("/api/systems/cartpole", headers={"X-Request-ID": "nginx-0123456789"})
        assert r.status_code == 200
        assert r.headers["x-request-id"] == "nginx-0123456789"  # the router's id is kept
        c.get("/healthz")  # a probe: its access line is DEBUG, below the log's level
        r = c.get("/api/systems/nope", headers={"X-Request-ID": 'bad"id\\'})
        assert r.status_code == 404
        new_id = r.headers["x-request-id"]
    assert new_id != 'bad"id\\' and len(new_id) == 16  # a strange one is replaced
    lines = json_lines()
    for line in lines:
        assert {"time", "level", "logger", "message"} <= set(line), line
        assert line["time"].endswith("+00:00")
    access = [line for line in lines if line["logger"] == ACCESS_LOGGER]
    assert [(a["method"], a["path"], a["status"], a["request_id"]) for a in access] == [
        ("GET", "/api/systems/cartpole", 200, "nginx-0123456789"),
        ("GET", "/api/systems/nope", 404, new_id),
    ]
    assert access[0]["message"] == "GET /api/systems/cartpole 200"
    assert access[0]["duration_ms"] >= 0 and access[0]["client"] == "testclient"


def test_text_logs_write_no_access_lines_of_their_own(json_lines):
    with TestClient(make_app()) as c:  # text: uvicorn's access log, as always
        r = c.get("/healthz")
    assert r.headers["x-request-id"]  # the id is there all the same
    assert not [line for line in json_lines() if line["logger"] == ACCESS_LOGGER]


def test_a_line_logged_while_serving_a_request_carries_its_id(json_lines):
    app = make_app(log_format="json")

    @app.get("/log-something")
    def log_something() -> dict:
        logging.getLogger("lagrangelab.test").warning("something %s", "happened")
        return {}

    with TestClient(app) as c:
        rid = c.get("/log-something", headers={"X-Request-ID": "req-abcdef12"}).headers[
            "x-request-id"
        ]
    (line,) = [x for x in json_lines() if x["logger"] == "lagrangelab.test"]
    assert (line["level"], line["message"], line["request_id"]) == (
        "WARNING",
        "something happened",
        rid,
    )


def test_configure_logging_json_writes_one_object_a_line_for_every_logger(capsys):
    root = logging.getLogger()
    saved = root.handlers[:], root.level
    # as an earlier uvicorn.Config in this process may have left it: its own handler, WARNING
    logging.getLogger("uvicorn.error").setLevel(logging.WARNING)
    try:
        configure_logging("json")
        logging.getLogger("uvicorn.error").info("Started server process")
        try:
            raise ValueError("boom")
        except ValueError:
            logging.getLogger("lagrangelab.app").exception("it broke")
    finally:
        root.handlers[:] = saved[0]
        root.setLevel(saved[1])
    lines = [json.loads(line) for line in capsys.readouterr().err.splitlines()]
    assert [(x["logger"], x["level"], x["message"]) for x in lines] == [
        ("uvicorn.error", "INFO", "Started server process"),
        ("lagrangelab.app", "ERROR", "it broke"),
    ]
    assert "ValueError: boom" in lines[1]["exc"]


def test_a_database_that_hangs_holds_one_thread_whatever_the_probes(monkeypatch):
    monkeypatch.setattr(health, "DB_TIMEOUT", 0.05)
    release, calls = threading.Event(), []

    class Hanging:
        @property
        def engine(self):
            calls.append(1)
            release.wait(60)  # a database that does not answer
            raise ConnectionError("gone")

        def close(self) -> None:
            pass

    app = make_app()
    with TestClient(app) as c:  # one event loop for every probe, as in a server
        app.state.attempts = Hanging()
        for _ in range(3):
            r = c.get("/readyz")
            assert r.status_code == 503
            assert r.json()["reasons"] == ["the database did not answer within 0.05 s"]
        assert len(calls) == 1  # the later probes wait on the first ping, not on new threads
        release.set()
        while not app.state.database_ping.done():
            time.sleep(0.01)
        (reason,) = c.get("/readyz").json()["reasons"]
    assert reason == "the database cannot be reached: ConnectionError: gone"
    assert len(calls) == 2

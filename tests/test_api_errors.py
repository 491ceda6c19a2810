"""One error hierarchy for the API: routes raise ``ApiError``s, one handler answers them."""

from __future__ import annotations

import ast
from pathlib import Path

from fastapi import FastAPI
from fastapi.testclient import TestClient

from lagrangelab.api.errors import (
    ApiError,
    InvalidInput,
    NotFound,
    TooManyRequests,
    Unauthorized,
    Unavailable,
    install_error_handlers,
    invalid_body,
)
from lagrangelab.app import Settings, create_app

API = Path(__file__).resolve().parents[1] / "server" / "lagrangelab" / "api"


def test_no_route_writes_its_own_422():
    """The 422 body is built in api/errors.py only (it was copied into five routes)."""
    found = []
    for path in sorted(API.rglob("*.py")):
        if path.name == "errors.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef) and node.name == "_error":
                found.append(f"{path.name}:{node.lineno}: def _error")
            if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "HTTPException":
                codes = [k.value for k in node.keywords if k.arg == "status_code"]
                if any(isinstance(c, ast.Constant) and c.value == 422 for c in codes):
                    found.append(f"{path.name}:{node.lineno}: HTTPException(status_code=422)")
    assert not found, found


def test_routes_services_and_dependencies_raise_no_httpexception():
    """A refusal is an ``ApiError`` (its status and headers in errors.py), not an
    ``HTTPException`` spelled out at the call, raised or subclassed: in the routes, the
    services and the dependencies, the guards' middleware, the viewer and the app's pages."""
    found = []
    for path in [
        API / "deps.py",
        API / "guards.py",
        API.parent / "viewer.py",
        API.parent / "app.py",
        *sorted((API / "routes").glob("*.py")),
        *sorted((API / "services").glob("*.py")),
    ]:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            named = []
            if isinstance(node, ast.Call):
                named = [node.func]
            elif isinstance(node, ast.ClassDef):
                named = node.bases
            elif isinstance(node, ast.ImportFrom):
                found += [
                    f"{path.relative_to(API.parent)}:{node.lineno}: imports HTTPException"
                    for alias in node.names
                    if alias.name == "HTTPException"
                ]
            for name in named:
                if getattr(name, "id", getattr(name, "attr", "")) == "HTTPException":
                    found.append(f"{path.relative_to(API.parent)}:{node.lineno}")
    assert not found, found


def _raising(exc: Exception):
    def route():
        raise exc

    return route


def test_an_api_error_answers_with_its_headers():
    app = FastAPI()
    install_error_handlers(app)
    refusals = {
        "/limited": TooManyRequests("slow down", 7),
        "/limited-unknown": TooManyRequests("slow down"),
        "/token": Unauthorized("a token is needed"),
        "/busy": Unavailable("busy", retry_after=5),
        "/gone": NotFound("no such session"),
    }
    for path, exc in refusals.items():
        app.add_api_route(path, _raising(exc))
    with TestClient(app) as c:
        r = c.get("/limited")
        assert (r.status_code, r.headers.get("retry-after"), r.json()) == (
            429,
            "7",
            {"detail": "slow down"},
        )
        assert "retry-after" not in c.get("/limited-unknown").headers
        r = c.get("/token")
        assert (r.status_code, r.headers.get("www-authenticate")) == (401, "Bearer")
        r = c.get("/busy")
        assert (r.status_code, r.headers.get("retry-after")) == (503, "5")
        r = c.get("/gone")
        assert (r.status_code, r.json()) == (404, {"detail": "no such session"})


def test_every_api_error_is_answered_with_its_status_and_detail():
    class Conflict(ApiError):
        status_code = 409

    app = FastAPI()
    install_error_handlers(app)

    @app.get("/bad")
    def bad():
        raise invalid_body(["q", 2], "q[2] must be in [−2π, 2π] rad")

    @app.get("/conflict")
    def conflict():
        raise Conflict("taken")

    with TestClient(app) as c:
        r = c.get("/bad")
        assert r.status_code == 422
        assert r.json() == {
            "detail": [
                {
                    "loc": ["body", "q", 2],
                    "msg": "q[2] must be in [−2π, 2π] rad",
                    "type": "value_error",
                }
            ]
        }
        assert c.get("/conflict").status_code == 409
        assert c.get("/conflict").json() == {"detail": "taken"}
    assert (
        str(InvalidInput(["path", "system_id"], "no regressor")) == "path.system_id: no regressor"
    )


def test_a_route_of_the_app_answers_through_the_hierarchy():
    with TestClient(create_app(Settings(warm=False, viewer=False))) as c:
        r = c.post("/api/systems/cartpole/dynamics", json={"q": [0.0], "qd": [0.0, 0.0]})
        assert r.status_code == 422
        (err,) = r.json()["detail"]
        assert err["loc"] == ["body", "q"] and "2 entries" in err["msg"]
        r = c.post(
            "/api/systems/cartpole/dynamics",
            json={"q": [0.0, 0.0], "qd": [0.0, 0.0], "params": {"M": -5}},
        )
        assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "params", "M"]

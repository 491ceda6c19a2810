"""Every number of every request, absurd: never a 5xx, and a 422 names the field and its range.

The routes and their numeric fields are read from the app's OpenAPI schema, so a new route
or field is swept without touching this file. For each route a valid body is built from
the schema (examples, defaults, ranges, and the coordinate count of the system in the
path) and checked to succeed; then each numeric field in turn — a number, the first entry
of a list, a parameter by name, each end of a range pair — is sent as ``1e300``,
``-1e300``, ``1e-320``, the raw JSON tokens ``NaN``, ``Infinity`` and ``-Infinity``
(Python's JSON reader takes them) and an integer of 401 digits: a 422 whose ``loc`` is
that field and whose ``msg`` states an interval. ``1e-320`` is often inside the range: it
may succeed, or meet another rule of the field (a pair's low < high) and be a 422 naming
the field or the pair it is in.
"""

from __future__ import annotations

import json
import re
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

import lagrangelab as ll
from lagrangelab.app import Settings, create_app
from lagrangelab.numeric.simulate import simulate
from limits import NO_CLIENT_LIMITS

BAD = ["1e300", "-1e300", "1e-320", "NaN", "Infinity", "-Infinity", "1" * 401]
INSIDE = "1e-320"  # a subnormal: absurd, but inside most ranges
MARK = "__BAD_NUMBER__"  # stands for the bad token in the JSON text
INTERVAL = re.compile(r"[\[(]\s*-?[\d.]+(e[+-]?\d+)?\s*,\s*-?[\d.]+(e[+-]?\d+)?\s*[\])]")
# the system a route is tried with, in this order, until its valid body succeeds: the
# cheap ones first (the PUMA's gravity and the grasp only exist for their own system)
SYSTEMS = ["inverted_pendulum", "planar_elbow", "two_fingers", "puma560"]


@pytest.fixture(scope="module")
def client():
    # the sessions the sweep creates expire soon: they would all keep running meanwhile;
    # the sweep is one client sending hundreds of requests, so the per-client limits (the
    # security tests' subject) are out of its way
    app = create_app(Settings(warm=False, session_expiry=1.0, **NO_CLIENT_LIMITS))
    with TestClient(app, raise_server_exceptions=False) as c:
        yield c


def _resolve(schema: dict, spec: dict) -> dict:
    while "$ref" in schema:
        schema = spec["components"]["schemas"][schema["$ref"].rsplit("/", 1)[1]]
    if "anyOf" in schema:  # Optional[X]: the X
        branches = [b for b in schema["anyOf"] if b.get("type") != "null"]
        schema = {
            **_resolve(branches[0], spec),
            **{k: v for k, v in schema.items() if k != "anyOf"},
        }
    return schema


def _number(schema: dict) -> float | int:
    """A valid number for a numeric schema: its default or example, else inside its range."""
    for key in ("default", "examples"):
        if key in schema and schema[key] is not None:
            v = schema[key][0] if key == "examples" else schema[key]
            if isinstance(v, int | float):
                return v
    lo = schema.get("minimum", schema.get("exclusiveMinimum"))
    hi = schema.get("maximum")
    # small: 0 where allowed, a duration of 1 s, not half the cap (the runs stay short)
    if lo is not None and hi is not None:
        zero_ok = lo < 0 or (lo == 0 and "minimum" in schema)
        v = 0 if zero_ok and hi >= 0 else lo + 1 if lo + 1 <= hi else (lo + hi) / 2
    elif lo is not None:
        v = lo + 1
    else:
        v = 0.1
    return int(v) if schema.get("type") == "integer" else v


def _valid(schema: dict, spec: dict, system: dict, name: str = "") -> Any:
    """A valid value for ``schema`` with every optional field filled in too (so that each
    numeric field has a place in the body), lists sized for ``system``'s coordinates."""
    schema = _resolve(schema, spec)
    if "examples" in schema and not isinstance(schema["examples"][0], int | float):
        return schema["examples"][0]
    kind = schema.get("type")
    if "enum" in schema:
        return schema.get("default", schema["enum"][0])
    if kind in ("number", "integer"):
        return _number(schema)
    if kind == "array":
        if "prefixItems" in schema:
            return [_valid(s, spec, system) for s in schema["prefixItems"]]
        return [_valid(schema["items"], spec, system) for _ in range(system["n"])]
    if kind == "object":
        props = schema.get("properties", {})
        out = {k: _valid(s, spec, system, k) for k, s in props.items()}
        values = schema.get("additionalProperties")
        if isinstance(values, dict) and values.get("type") in ("number", "integer"):
            # a dict of numbers by name: the parameters, so a real name and its default
            first = system["parameters"][0]
            out[first["name"]] = first["default"]
        return out
    if "default" in schema:
        return schema["default"]
    if kind == "boolean":
        return False
    if kind == "string":
        return system["id"] if name == "system" else "x"
    return None


def _slots(body: Any, path: tuple = ()) -> list[tuple]:
    """Paths of keys and indices to every number in a body (the first of a list)."""
    if isinstance(body, bool):
        return []
    if isinstance(body, int | float):
        return [path]
    if isinstance(body, dict):
        return [s for k, v in body.items() for s in _slots(v, (*path, k))]
    if isinstance(body, list) and body:
        firsts = (
            body
            if all(not isinstance(x, list | dict) for x in body) and len(body) == 2
            else body[:1]
        )
        return [s for i, v in enumerate(firsts) for s in _slots(v, (*path, i))]
    return []


def _put(body: Any, path: tuple, value: Any) -> Any:
    """A copy of ``body`` with ``value`` at ``path``."""
    body = json.loads(json.dumps(body))
    holder = body
    for key in path[:-1]:
        holder = holder[key]
    holder[path[-1]] = value
    return body


def _routes(client) -> list[tuple[str, str, dict | None, list[dict]]]:
    """(method, path, body schema, numeric query parameters) of every route with numbers."""
    spec = client.app.openapi()
    out = []
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            body = op.get("requestBody", {}).get("content", {}).get("application/json", {})
            query = [
                p
                for p in op.get("parameters", [])
                if p["in"] == "query"
                and _resolve(p.get("schema", {}), spec).get("type") in ("number", "integer")
            ]
            if body.get("schema") or query:
                out.append((method.upper(), path, body.get("schema"), query))
    return out


def _ask(client, method: str, url: str, body: Any, bad: str | None = None, query=None):
    text = json.dumps(body)
    if bad is not None:
        text = text.replace(json.dumps(MARK), bad)
    headers = {"content-type": "application/json"}
    return client.request(
        method, url, content=text if body is not None else None, headers=headers, params=query
    )


# an exercise of the system whose answer is a piece of its model (POST …/motion), for
# which the answer's example in the schema is right
EXERCISE_OF = {"inverted_pendulum": "pendulum-eom"}


def _url(client, path: str, system: dict) -> str:
    url = path.replace("{system_id}", system["id"])
    url = url.replace("{exercise_id}", EXERCISE_OF.get(system["id"], "no-such-exercise"))
    if "{session_id}" in url:  # a paused session of the system, made once
        key = ("session", system["id"])
        sid = SESSIONS.get(key)
        if sid is None or client.get(f"/api/sessions/{sid}").status_code != 200:
            r = client.post("/api/sessions", json={"system": system["id"], "running": False})
            assert r.status_code == 201, r.text
            sid = SESSIONS[key] = r.json()["id"]
        url = url.replace("{session_id}", sid)
    return url


SESSIONS: dict = {}


def _systems(client) -> dict[str, dict]:
    r = client.get("/api/systems")
    assert r.status_code == 200, r.text
    return {s["id"]: s for s in r.json()}


def test_the_sweep_finds_the_routes_with_numbers(client):
    """The enumeration is not empty: the state-carrying routes are among what it sweeps."""
    found = {path for _, path, _, _ in _routes(client)}
    assert {
        "/api/systems/{system_id}/dynamics",
        "/api/systems/{system_id}/simulate",
        "/api/sessions",
    } <= found


def _cases(client, field: str | None = None):
    """Per route (with a body field ``field``, if given): the system it works with, its
    valid body (checked to succeed) and the body's numbers."""
    spec = client.app.openapi()
    systems = _systems(client)
    for method, path, schema, query in _routes(client):
        some = _valid(schema, spec, systems[SYSTEMS[0]]) if schema else {}
        if field is not None and field not in some:
            continue
        if not query and not _slots(some):
            continue  # no number in it (an answer to an exercise is text)
        tried = []
        for sid in SYSTEMS:
            system = systems[sid]
            body = _valid(schema, spec, system) if schema else None
            r = _ask(client, method, _url(client, path, system), body)
            tried.append((sid, r.status_code, r.text[:200]))
            if r.status_code < 300:
                break
        else:
            pytest.fail(f"{method} {path}: no body made from its schema succeeds: {tried}")
        yield method, path, query, system, body


def test_absurd_numbers_in_every_field_are_422s_naming_the_field_and_its_range(client):
    failures = []
    swept = 0
    for method, path, query, system, body in _cases(client):
        slots = _slots(body)
        for slot in slots:
            marked = _put(body, slot, MARK)
            for bad in BAD:
                r = _ask(client, method, _url(client, path, system), marked, bad)
                swept += 1
                where = f"{method} {path} {'.'.join(map(str, slot))}={bad[:12]}"
                if r.status_code >= 500:
                    failures.append(f"{where}: {r.status_code} {r.text[:200]}")
                elif r.status_code == 422 and bad == INSIDE:
                    loc = ["body", *map(str, slot)]
                    locs = [[str(x) for x in d["loc"]] for d in r.json()["detail"]]
                    if not any(x and loc[: len(x)] == x and len(x) > 1 for x in locs):
                        failures.append(f"{where}: 422 naming another field: {r.text[:300]}")
                elif r.status_code == 422:
                    loc = ["body", *map(str, slot)]
                    named = [d for d in r.json()["detail"] if [str(x) for x in d["loc"]] == loc]
                    if not named or not INTERVAL.search(named[0]["msg"]):
                        failures.append(f"{where}: 422 without its field and range: {r.text[:300]}")
                elif r.status_code >= 300 and bad != INSIDE:
                    failures.append(f"{where}: {r.status_code} {r.text[:200]}")
        for p in query:
            for bad in BAD:
                r = client.request(
                    method, _url(client, path, system), params={p["name"]: bad}, json=body
                )
                swept += 1
                if r.status_code >= 500 or (r.status_code == 422 and not INTERVAL.search(r.text)):
                    failures.append(
                        f"{method} {path} ?{p['name']}={bad[:12]}: {r.status_code} {r.text[:200]}"
                    )
    assert swept > 100
    assert not failures, "\n".join(failures)


# The input descriptions' numbers (the ``input`` object is free-form in the schema: these are
# its fields, by type, as numeric/inputs.py reads them), for a system with one input.
INPUT_FIELDS = [
    ({"type": "constant", "values": [1.0]}, "values"),
    ({"type": "step", "values": [1.0], "t0": 0.1}, "values"),
    ({"type": "step", "values": [1.0], "t0": 0.1}, "t0"),
    ({"type": "ramp", "slope": [1.0]}, "slope"),
    ({"type": "sine", "amplitude": [1.0], "frequency": 1.0}, "amplitude"),
    ({"type": "sine", "amplitude": [1.0], "offset": [0.0]}, "offset"),
    ({"type": "sine", "amplitude": [1.0], "frequency": 1.0}, "frequency"),
    ({"type": "sine", "amplitude": [1.0], "phase": 0.0}, "phase"),
    ({"type": "lqr", "target": [0.0]}, "target"),
    ({"type": "lqr", "R": [1.0]}, "R"),
]


def test_absurd_numbers_in_an_input_description_are_422s_naming_the_key(client):
    """Every route whose body takes an ``input`` (simulate, a session's create and
    PATCH): each number of each input type, absurd, is a 422 at ``input.<key>`` with the
    range — never a 500 (``10**400`` overflowed ``float()`` into one)."""
    failures, swept = [], 0
    for method, path, _, system, body in _cases(client, "input"):
        if len(system["inputs"]) != 1:
            continue
        for cfg, key in INPUT_FIELDS:
            value = cfg[key]
            marked = {**body, "input": {**cfg, key: [MARK] if isinstance(value, list) else MARK}}
            for bad in BAD:
                r = _ask(client, method, _url(client, path, system), marked, bad)
                swept += 1
                where = f"{method} {path} input {cfg['type']}.{key}={bad[:12]}"
                if r.status_code >= 500:
                    failures.append(f"{where}: {r.status_code} {r.text[:200]}")
                elif r.status_code == 422:
                    locs = [[str(x) for x in d["loc"]] for d in r.json()["detail"]]
                    msgs = [d["msg"] for d in r.json()["detail"]]
                    if ["body", "input", key] not in locs:
                        failures.append(f"{where}: 422 not at input.{key}: {r.text[:300]}")
                    elif bad != INSIDE and not any(INTERVAL.search(m) for m in msgs):
                        failures.append(f"{where}: 422 without the range: {r.text[:300]}")
                elif r.status_code >= 300 or bad != INSIDE:
                    failures.append(f"{where}: {r.status_code} {r.text[:200]}")
    assert swept >= 2 * len(INPUT_FIELDS) * len(BAD)
    assert not failures, "\n".join(failures)


def test_simulate_turns_an_overflow_into_the_blow_up_warning():
    """The library below the API: a state too large for its dynamics stops the run with a
    warning (math's OverflowError included), and one whose energy overflows at once is a
    ValueError that says so — never an OverflowError from deep inside."""
    model = ll.compile(ll.derive(ll.load_system("planar_elbow")))
    for backend, integrator in [
        ("auto", "rk4"),
        ("numpy", "rk4"),
        ("auto", "rk45"),
        ("auto", "midpoint"),
    ]:
        m = model.with_backend(backend)
        tr = simulate(m, [0.1, 0.2], [1e150, -1e150], 1.0, integrator=integrator)
        assert tr.warning and "stopped" in tr.warning, (backend, integrator, tr.warning)
        assert np.all(np.isfinite(tr.q)) and np.all(np.isfinite(tr.energy))
    with pytest.raises(ValueError, match="too large"):
        simulate(model, [0.1, 0.2], [1e300, 0.0], 1.0)

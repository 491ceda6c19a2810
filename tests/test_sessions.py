"""``/api/sessions``: the lifecycle of a live simulation through the API.

Create, time advances, PATCH of parameters reflected in the state and energies, reset and a
new initial state, play/pause, speed, delete, expiry after the last stream left (with a
short expiry), 404 and 422; the stream websocket; the viewer proxy's handshake.
"""

from __future__ import annotations

import json
import math
import threading
import time

import pytest
from fastapi.testclient import TestClient

from lagrangelab.app import Settings, create_app

EXPIRY = 3.0  # short, but longer than a stall of a busy 2-core machine and than the
# tests that poll a session (a GET does not keep it alive) wait for it


@pytest.fixture(scope="module")
def client():
    # these tests start many sessions from one client: its quotas are test_security_*'s
    app = create_app(
        Settings(warm=False, session_expiry=EXPIRY, session_limit=1000, sessions_per_client=1000)
    )
    # (another app of this process, the browser tests' server, may have a ticker of its own)
    before = set(threading.enumerate())
    with TestClient(app) as c:
        yield c
    # the lifespan stopped the ticker and the viewer: no thread of ours is left
    ours = {t.name for t in threading.enumerate() if t not in before}
    assert "lagrangelab-sessions" not in ours


def _create(client, **body):
    r = client.post("/api/sessions", json={"system": "inverted_pendulum", **body})
    assert r.status_code == 201, r.text
    return r.json()


def _wait(client, sid, pred, timeout=5.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        s = client.get(f"/api/sessions/{sid}").json()
        if pred(s):
            return s
        time.sleep(0.02)
    raise AssertionError(f"condition not reached: {s}")


def test_create_returns_urls_and_the_state_advances(client):
    out = _create(client, q0=[0.3])
    sid = out["id"]
    assert out["viewer_url"].endswith(f"/viewer/{sid}/")
    assert out["stream_url"].startswith("ws") and out["stream_url"].endswith(f"/{sid}/stream")
    assert out["t"] == 0.0 and out["q"] == [0.3] and out["running"] is True
    s = _wait(client, sid, lambda s: s["t"] > 0.2)
    assert s["q"][0] > 0.3  # it falls away from the upright
    E = s["kinetic_energy"] + s["potential_energy"]
    assert math.isclose(E, 9.81 * math.cos(0.3), rel_tol=1e-6)  # conserved (RK4, 1 ms)
    client.delete(f"/api/sessions/{sid}")


def test_patch_params_changes_the_energy_live(client):
    sid = _create(client, q0=[0.5], running=False)["id"]
    V1 = client.get(f"/api/sessions/{sid}").json()["potential_energy"]
    r = client.patch(f"/api/sessions/{sid}", json={"params": {"m": 2.0, "l": 0.5}})
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["params"]["m"] == 2.0 and out["params"]["g"] == 9.81
    assert math.isclose(out["potential_energy"], V1 * 2 * 0.5)  # V = m g l cos θ
    assert out["params_version"] == 1  # a client restarts its energy reference here
    assert out["q"] == [0.5] and out["t"] == 0.0  # the state is kept
    # running, the new parameters act: a shorter pendulum falls faster
    client.patch(f"/api/sessions/{sid}", json={"running": True})
    s = _wait(client, sid, lambda s: s["t"] >= 0.3)
    assert s["params"]["l"] == 0.5 and s["kinetic_energy"] > 0
    client.delete(f"/api/sessions/{sid}")


def test_reset_and_new_initial_state_restart(client):
    sid = _create(client, q0=[0.2], speed=2.0)["id"]
    _wait(client, sid, lambda s: s["t"] > 0.3)
    out = client.patch(f"/api/sessions/{sid}", json={"reset": True, "running": False}).json()
    assert out["t"] == 0.0 and out["q"] == [0.2] and out["running"] is False
    out = client.patch(f"/api/sessions/{sid}", json={"q0": [-0.4], "qd0": [1.0]}).json()
    assert out["t"] == 0.0 and out["q"] == [-0.4] and out["qd"] == [1.0]
    assert out["q0"] == [-0.4] and out["speed"] == 2.0
    time.sleep(0.2)
    assert client.get(f"/api/sessions/{sid}").json()["t"] == 0.0  # paused stays put
    client.delete(f"/api/sessions/{sid}")


def test_resume_carries_on_from_the_state_a_lost_session_had(client):
    """A page rebuilding a session the server lost: its parameters, input and last state
    come back; the initial state stays what a reset returns to."""
    out = _create(
        client,
        q0=[0.2],
        params={"l": 1.5},
        input={"type": "constant", "values": [0.5]},
        running=False,
        resume={"t": 4.25, "q": [-0.7], "qd": [1.1]},
    )
    sid = out["id"]
    assert out["t"] == 4.25 and out["q"] == [-0.7] and out["qd"] == [1.1]
    assert out["q0"] == [0.2] and out["params"]["l"] == 1.5 and out["running"] is False
    assert out["input"]["type"] == "constant"
    out = client.patch(f"/api/sessions/{sid}", json={"reset": True}).json()
    assert out["t"] == 0.0 and out["q"] == [0.2]
    client.delete(f"/api/sessions/{sid}")
    # running: it moves on from the resumed time, not from 0
    sid = _create(client, q0=[0.1], resume={"t": 10.0, "q": [0.3], "qd": [0.0]})["id"]
    s = _wait(client, sid, lambda s: s["t"] > 10.1)
    assert s["q"][0] > 0.3  # it falls on from where it was
    client.delete(f"/api/sessions/{sid}")


def test_input_shows_in_the_state_and_can_be_removed(client):
    body = {"system": "planar_elbow", "input": {"type": "pd_gravity", "kp": 30, "target": [1, 0]}}
    r = client.post("/api/sessions", json=body)
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    s = _wait(client, sid, lambda s: s["t"] > 1.5)
    assert abs(s["q"][0] - 1.0) < 0.2  # the controller holds the arm near its target
    out = client.patch(f"/api/sessions/{sid}", json={"input": {}}).json()
    assert out["input"] is None and out["u"] == [0.0, 0.0]
    client.delete(f"/api/sessions/{sid}")


def test_input_power_and_work_balance_the_energy(client):
    """Cart-pole with a constant force f on the cart: P = τᵀ q̇ = f ẋ (B = (1, 0)ᵀ) and
    E(t) − E(0) = W(t) = ∫ P dt up to RK4's error at 1 ms."""
    f = 2.0
    body = {"system": "cartpole", "q0": [0.0, 0.3], "input": {"type": "constant", "values": [f]}}
    r = client.post("/api/sessions", json=body)
    assert r.status_code == 201, r.text
    start = r.json()
    sid = start["id"]
    assert start["work"] == 0.0 and start["power"] == 0.0  # at rest: q̇ = 0
    E0 = start["kinetic_energy"] + start["potential_energy"]
    _wait(client, sid, lambda s: s["t"] > 0.5)
    s = client.patch(f"/api/sessions/{sid}", json={"running": False}).json()
    E = s["kinetic_energy"] + s["potential_energy"]
    assert s["work"] > 0.05  # the force pushed the cart along +x
    assert math.isclose(E - E0, s["work"], rel_tol=1e-6, abs_tol=1e-9), (E - E0, s["work"])
    assert math.isclose(s["power"], f * s["qd"][0], rel_tol=1e-12)
    # the stream carries them too, and a reset starts the work again from zero
    with client.websocket_connect(f"/api/sessions/{sid}/stream") as ws:
        msg = json.loads(ws.receive_text())
    assert msg["work"] == s["work"] and msg["power"] == s["power"]
    out = client.patch(f"/api/sessions/{sid}", json={"reset": True}).json()
    assert out["work"] == 0.0 and out["t"] == 0.0
    client.delete(f"/api/sessions/{sid}")


@pytest.mark.parametrize("integrator, tol", [("rk4", 1e-9), ("midpoint", 1e-4), ("rk45", 1e-8)])
@pytest.mark.parametrize(
    "system_id, input",
    [
        ("cartpole", {"type": "constant", "values": [2.0]}),
        ("inverted_pendulum", {"type": "constant", "values": [1.5]}),  # τ = −f l cos θ moves
        ("planar_elbow", {"type": "pd", "kp": 20, "kd": 2, "target": [1, 0]}),
    ],
)
def test_session_work_matches_the_energy_change(system_id, input, integrator, tol):
    """W is integrated with the motion on every stepping path: |E − E₀ − W| ≤ tol·|W|
    (the implicit midpoint rule is second order: its energy error is the larger)."""
    import numpy as np

    import lagrangelab as ll
    from lagrangelab.simulation.session import Session

    model = ll.compile(ll.derive(ll.load_system(system_id)))
    q0 = np.zeros(model.nq)
    q0[-1] = 0.3
    s = Session("w", model, q0=q0, qd0=np.full(model.n, 0.2), input=input, integrator=integrator)
    E0 = s.kinetic_energy + s.potential_energy
    for _ in range(30):  # half a second of display frames
        s.advance(1 / 60)
    st = s.snapshot()
    residual = st["kinetic_energy"] + st["potential_energy"] - E0 - st["work"]
    assert abs(st["work"]) > 0.05
    assert abs(residual) <= tol * abs(st["work"]), (residual, st["work"])


def test_blow_up_pauses_with_a_warning(client):
    # the largest velocities allowed (1e6 rad/s): C(q, q̇) q̇ overflows within a frame
    sid = _create(client, system="planar_elbow", qd0=[1e6, -1e6])["id"]
    s = _wait(client, sid, lambda s: s["warning"] is not None)
    assert s["running"] is False and "paused" in s["warning"]
    assert all(math.isfinite(x) for x in s["q"])  # the last good state is kept
    client.delete(f"/api/sessions/{sid}")


def test_delete_then_404(client):
    sid = _create(client)["id"]
    assert client.delete(f"/api/sessions/{sid}").status_code == 204
    for method in ("get", "delete"):
        r = getattr(client, method)(f"/api/sessions/{sid}")
        assert r.status_code == 404 and "no session" in r.json()["detail"]
    r = client.patch(f"/api/sessions/{sid}", json={"running": False})
    assert r.status_code == 404
    assert client.post("/api/sessions", json={"system": "nope"}).status_code == 404


@pytest.mark.parametrize(
    "body, loc, text",
    [
        ({"params": {"m": -1}}, ["body", "params", "m"], "m must be in [0.001, 50] kg"),
        ({"params": {"mass": 1}}, ["body", "params", "mass"], "unknown parameter"),
        ({"q0": [0.1, 0.2]}, ["body", "q0"], "q0 must have 1 entries (theta)"),
        ({"qd0": []}, ["body", "qd0"], "must have 1 entries"),
        ({"speed": 100}, ["body", "speed"], "in [0.01, 10]"),
        ({"input": {"type": "warp"}}, ["body", "input", "type"], "unknown input type"),
        ({"input": {"type": "pd"}}, ["body", "input", "type"], "fully actuated"),
        ({"reset": "maybe"}, ["body", "reset"], "valid boolean"),
        ({"colour": 1}, ["body", "colour"], "Extra inputs"),
    ],
)
def test_patch_422_names_the_field(client, body, loc, text):
    sid = _create(client, running=False)["id"]
    before = client.get(f"/api/sessions/{sid}").json()
    r = client.patch(f"/api/sessions/{sid}", json=body)
    assert r.status_code == 422, r.text
    err = r.json()["detail"][0]
    assert err["loc"] == loc and text in err["msg"], err
    after = client.get(f"/api/sessions/{sid}").json()
    assert after["params"] == before["params"] and after["input"] == before["input"]
    client.delete(f"/api/sessions/{sid}")


@pytest.mark.parametrize(
    "body, loc",
    [
        ({"system": "free_body", "integrator": "midpoint"}, ["body", "integrator"]),
        ({"system": "free_body", "q0": [0, 0, 0, 0, 0, 0, 0]}, ["body", "q0"]),
        ({"system": "cartpole", "q0": [0.0]}, ["body", "q0"]),
        ({"system": "cartpole", "integrator": "euler"}, ["body", "integrator"]),
        ({"system": "cartpole", "params": {"l": 99}}, ["body", "params", "l"]),
        (
            {"system": "cartpole", "resume": {"t": 1, "q": [0.0], "qd": [0, 0]}},
            ["body", "resume", "q"],
        ),
        (
            {"system": "cartpole", "resume": {"t": -1, "q": [0, 0], "qd": [0, 0]}},
            ["body", "resume", "t"],
        ),
        ({"system": "cartpole", "resume": {"q": [0, 0], "qd": [0, 0]}}, ["body", "resume", "t"]),
        (
            {"system": "free_body", "resume": {"t": 0, "q": [0] * 7, "qd": [0] * 6}},
            ["body", "resume", "q"],
        ),
    ],
)
def test_create_422(client, body, loc):
    r = client.post("/api/sessions", json=body)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == loc


def test_non_finite_numbers_are_422_not_500(client):
    raw = '{"system": "cartpole", "q0": [0.0, NaN]}'  # Python's JSON parser accepts NaN
    r = client.post("/api/sessions", content=raw, headers={"content-type": "application/json"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "q0", "1"]


def test_stream_pushes_the_state_and_expiry_follows_its_end(client):
    sid = _create(client, q0=[0.3])["id"]
    with client.websocket_connect(f"/api/sessions/{sid}/stream") as ws:
        msgs = [json.loads(ws.receive_text()) for _ in range(6)]
        assert client.get(f"/api/sessions/{sid}").json()["streams"] == 1
        time.sleep(EXPIRY * 1.5)  # attached: it does not expire
    ts = [m["t"] for m in msgs]
    assert ts == sorted(ts) and ts[-1] > ts[0]
    assert {"q", "qd", "kinetic_energy", "potential_energy", "running"} <= set(msgs[0])
    time.sleep(EXPIRY + 1.0)  # gone for longer than the expiry (checked ≥ 4 times per expiry)
    assert client.get(f"/api/sessions/{sid}").status_code == 404


def test_stream_of_an_unknown_session_is_refused(client):
    from starlette.websockets import WebSocketDisconnect

    with pytest.raises(WebSocketDisconnect), client.websocket_connect("/api/sessions/x/stream"):
        pass


def test_viewer_page_and_proxy_handshake(client):
    import viser

    sid = _create(client, running=False)["id"]
    page = client.get(f"/viewer/{sid}/")
    assert page.status_code == 200 and "<html" in page.text[:200].lower()
    protocol = f"viser-v{viser.__version__}"
    with client.websocket_connect(f"/viewer/{sid}", subprotocols=[protocol]) as ws:
        assert ws.accepted_subprotocol == protocol  # passed through from viser
        assert ws.receive_bytes()  # viser's first messages arrive through the proxy
    client.delete(f"/api/sessions/{sid}")


def test_one_systems_sessions_are_stepped_together_as_they_would_be_alone():
    """The ticker steps the sessions whose τ is constant over a frame in one batched C
    call; each ends exactly where it ends stepping alone (Session.advance) — the others
    (a controller) are stepped one by one in the same tick."""
    import numpy as np

    import lagrangelab as ll
    from lagrangelab.simulation.manager import SessionManager
    from lagrangelab.simulation.session import Session

    model = ll.compile(ll.derive(ll.load_system("planar_elbow")))
    if model.c is None:
        pytest.skip("no C compiler: every session is stepped alone")
    settings = [
        {"q0": [0.5, 0.3]},
        {"q0": [-1.0, 2.0], "params": {"m2": 2.0}, "speed": 2.5},
        {"q0": [0.1, 0.0], "input": {"type": "constant", "values": [3.0, -1.0]}},
        {"q0": [0.0, 0.0], "input": {"type": "pd_gravity", "kp": 30, "target": [1, 0]}},
        {"q0": [0.3, 0.3], "running": False},
    ]
    alone = [Session(f"a{i}", model, **kw) for i, kw in enumerate(settings)]
    together = [Session(f"b{i}", model, **kw) for i, kw in enumerate(settings)]
    calls = []
    c = model.c
    real = c.rk4_batch

    def counted(q, *args):
        calls.append(len(q))
        return real(q, *args)

    c.rk4_batch = counted
    try:
        for k in range(40):
            dt = 1 / 60 if k % 7 else 1 / 45  # an uneven frame now and then
            for s in alone:
                s.advance(dt)
            SessionManager._step(model, together, dt, 1e-3)
    finally:
        del c.rk4_batch
    assert calls and set(calls) == {3}  # the three with a constant τ, every frame
    for a, b in zip(alone, together, strict=True):
        assert np.array_equal(a.q, b.q) and np.array_equal(a.v, b.v), (a.q, b.q)
        assert a.t == b.t and a.work == b.work and a.frame == b.frame
    assert together[1].t > 2 * together[0].t - 0.01  # speed 2.5 took more steps
    assert together[4].t == 0.0  # paused

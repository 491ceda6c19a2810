"""The HTTP API against its contract (DESIGN.md, "HTTP API contract"), offline and fast."""

from __future__ import annotations

import random
import threading
import time

import pytest
import sympy as sp
from fastapi.testclient import TestClient
from sympy.parsing.sympy_parser import parse_expr

from lagrangelab import derive, load_system
from lagrangelab.api.deps import DerivationStore, course_of, load_available
from lagrangelab.api.services import warmup
from lagrangelab.app import Settings, create_app
from lagrangelab.export import RESULT_KEYS
from lagrangelab.systems import module_ids, system_ids

STEP_IDS = [
    "coordinates",
    "kinetic_energy",
    "potential_energy",
    "lagrangian",
    "dL_dqdot",
    "ddt",
    "dL_dq",
    "equations",
    "matrix_form",
    "christoffel",
    "coriolis",
    "gravity",
    "skew_symmetry",
    "regressor",
]


@pytest.fixture
def client(tmp_path, monkeypatch):
    """A client of a fresh app whose derivation cache is a temporary folder."""
    monkeypatch.setenv("LAGRANGELAB_CACHE", str(tmp_path / "cache"))
    with TestClient(create_app(Settings(warm=False))) as c:
        yield c


# --- reading `expr` back ------------------------------------------------------------------------
def symbols_of(spec) -> dict[str, sp.Symbol]:
    """Every name an `expr` may use: q, q_dot, q_ddot, parameters, inputs."""
    syms = (*spec.q, *spec.q_dot, *spec.q_ddot, *spec.params, *spec.u)
    return {s.name: s for s in syms}


def parse(text: str, spec) -> sp.Expr:
    # Our own output, parsed with the system's names as plain symbols (so `I1`, `E`, `gamma`
    # are never sympy's constants or functions).
    return parse_expr(text, local_dict=symbols_of(spec))


def same(a: sp.Expr, b: sp.Expr, spec, points: int = 3) -> bool:
    """Equal as functions: evaluated at random points (never by simplifying, DESIGN.md)."""
    syms = list(symbols_of(spec).values())
    rng = random.Random(7)
    for _ in range(points):
        pt = {s: sp.Float(rng.uniform(-1.5, 1.5), 30) for s in syms}
        if abs(complex(sp.N(sp.sympify(a).xreplace(pt) - sp.sympify(b).xreplace(pt), 30))) > 1e-20:
            return False
    return True


def assert_matrix(expr, M, spec):
    assert len(expr) == M.rows
    for r, row in enumerate(expr):
        assert len(row) == M.cols
        for c, text in enumerate(row):
            assert same(parse(text, spec), M[r, c], spec), (r, c, text)


def assert_vector(expr, M, spec):
    assert len(expr) == len(M)
    for k, text in enumerate(expr):
        assert same(parse(text, spec), M[k], spec), (k, text)


# --- systems --------------------------------------------------------------------------------------
def test_list_systems_has_every_system_with_the_contract_fields(client):
    r = client.get("/api/systems")
    assert r.status_code == 200, r.text
    systems = r.json()
    ids = [s["id"] for s in systems]
    # every system of the registry: the Python ones in the order of the course, then the
    # YAML systems of the lessons folder
    assert ids == list(system_ids())
    assert ids.index("falling_mass") < ids.index("cartpole") < ids.index("puma560")
    assert ids.index("free_body") < ids.index("spring_pendulum")
    assert "spring_pendulum" in ids
    assert {"falling_mass", "cartpole", "planar_elbow", "planar_elbow_remote"} <= set(ids)
    for s in systems:
        assert {"id", "title", "coordinates", "parameters", "inputs"} <= set(s)
        assert s["coordinates"], s["id"]
        for c in s["coordinates"]:
            assert {"name", "latex", "unit"} <= set(c)
        for p in s["parameters"]:
            assert {"name", "latex", "default", "min", "max", "unit"} <= set(p)
            assert p["min"] <= p["default"] <= p["max"], (s["id"], p)
        for i in s["inputs"]:
            assert {"name", "latex", "unit", "min", "max"} <= set(i)
            assert i["min"] <= 0 <= i["max"] and i["min"] < i["max"], (s["id"], i)


def test_list_systems_does_not_derive(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setenv("LAGRANGELAB_CACHE", str(tmp_path))
    app = create_app(Settings(warm=False))
    app.state.derivations = DerivationStore(derive_fn=lambda *a, **k: calls.append(a))
    with TestClient(app) as c:
        assert c.get("/api/systems").status_code == 200
        assert c.get("/api/systems/cartpole").status_code == 200
    assert calls == []


def test_one_system(client):
    r = client.get("/api/systems/cartpole")
    assert r.status_code == 200, r.text
    s = r.json()
    assert s["id"] == "cartpole"
    assert [c["name"] for c in s["coordinates"]] == ["x", "theta"]
    assert [p["name"] for p in s["parameters"]] == ["M", "m", "l", "g"]
    assert s["parameters"][1]["default"] == 0.1
    assert [(i["name"], i["min"], i["max"]) for i in s["inputs"]] == [("f", -10.0, 10.0)]


@pytest.mark.parametrize("path", ["/api/systems/nope", "/api/systems/nope/derivation"])
def test_unknown_system_is_404_listing_the_known_ids(client, path):
    r = client.get(path)
    assert r.status_code == 404, r.text
    detail = r.json()["detail"]
    assert "unknown system 'nope'" in detail
    for system_id in system_ids():
        assert system_id in detail


# --- derivations ----------------------------------------------------------------------------------
@pytest.mark.parametrize("system_id", ["planar_elbow", "cartpole"])
def test_derivation_steps_and_results(client, system_id):
    r = client.get(f"/api/systems/{system_id}/derivation")
    assert r.status_code == 200, r.text
    d = r.json()
    assert d["system"]["id"] == system_id
    assert [s["id"] for s in d["steps"]] == STEP_IDS
    for s in d["steps"]:
        assert s["title"] and s["latex"] and s["text"], s["id"]
    results = d["results"]
    assert set(RESULT_KEYS) <= set(results)
    for key in RESULT_KEYS:
        assert "latex" in results[key] and "expr" in results[key], key
    for key in (
        "mass_matrix",
        "coriolis_matrix",
        "gravity",
        "input_matrix",
        "christoffel",
        "regressor",
        "parameter_vector",
        "equations",
    ):
        assert results[key]["latex"], key
        assert results[key]["expr"] is not None, key
    for name, check in d["checks"].items():
        assert check["ok"] is True, (name, check)
        assert {"ok", "method", "detail", "title"} <= set(check)


@pytest.mark.parametrize("system_id", ["planar_elbow", "cartpole"])
def test_derivation_expr_reads_back_as_the_engines_quantities(client, system_id):
    d = client.get(f"/api/systems/{system_id}/derivation").json()["results"]
    spec = load_system(system_id)
    der = derive(spec, cache=False)
    assert_matrix(d["mass_matrix"]["expr"], der.mass_matrix, spec)
    assert_matrix(d["coriolis_matrix"]["expr"], der.coriolis_matrix, spec)
    assert_vector(d["gravity"]["expr"], der.gravity, spec)
    assert_matrix(d["input_matrix"]["expr"], der.input_matrix, spec)
    assert_vector(d["equations"]["expr"], der.equations, spec)
    assert_vector(d["equations"]["rhs"], der.generalized_forces, spec)
    assert_vector(d["generalized_forces"]["expr"], der.generalized_forces, spec)
    assert_matrix(d["regressor"]["expr"], der.regressor.Y, spec)
    assert_vector(d["parameter_vector"]["expr"], sp.Matrix(der.regressor.theta), spec)
    assert d["regressor"]["theta"] == d["parameter_vector"]["expr"]
    assert_vector(d["base_parameters"]["expr"], sp.Matrix(der.base.theta), spec)
    for key in ("kinetic_energy", "potential_energy", "lagrangian"):
        assert same(parse(d[key]["expr"], spec), getattr(der, key), spec), key
    n = spec.n
    for key, table in (("christoffel", der.christoffel), ("christoffel_mls", der.christoffel_mls)):
        expr = d[key]["expr"]
        assert d[key]["shape"] == [n, n, n]
        for i in range(n):
            for j in range(n):
                for k in range(n):
                    assert same(parse(expr[i][j][k], spec), table[i][j][k], spec), (key, i, j, k)


def test_regressor_times_theta_is_the_equations(client):
    """`Y θ` re-read from the JSON equals `D q̈ + C q̇ + g` re-read from the JSON."""
    spec = load_system("planar_elbow")
    d = client.get("/api/systems/planar_elbow/derivation").json()["results"]
    Y = sp.Matrix([[parse(e, spec) for e in row] for row in d["regressor"]["expr"]])
    theta = sp.Matrix([parse(e, spec) for e in d["parameter_vector"]["expr"]])
    lhs = sp.Matrix([parse(e, spec) for e in d["equations"]["expr"]])
    for k in range(spec.n):
        assert same((Y * theta)[k], lhs[k], spec)
    forms = d["regressor_forms"]["forms"]
    assert [f["name"] for f in forms] == ["lecture9", "lecture6"]
    assert all(f["ok"] and f["expr"] for f in forms)


def test_concurrent_requests_share_one_derivation(tmp_path, monkeypatch):
    monkeypatch.setenv("LAGRANGELAB_CACHE", str(tmp_path))
    calls = []

    def slow_derive(spec, *, cache):
        calls.append(spec.id)
        time.sleep(0.2)
        return derive(spec, cache=False)

    store = DerivationStore(derive_fn=slow_derive)
    spec = load_system("inverted_pendulum")
    out = []
    threads = [threading.Thread(target=lambda: out.append(store.get(spec))) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert calls == ["inverted_pendulum"]
    assert len(out) == 4 and all(o is out[0] for o in out)


# --- pages ----------------------------------------------------------------------------------------
def test_home_page(client):
    r = client.get("/")
    assert r.status_code == 200, r.text
    assert "text/html" in r.headers["content-type"]
    assert "Lagrange Lab" in r.text
    assert "/static/js/home.js" in r.text


@pytest.mark.parametrize(
    ("path", "kind"),
    [
        ("/static/js/api.js", "javascript"),
        ("/static/js/home.js", "javascript"),
        ("/static/css/style.css", "text/css"),
    ],
)
def test_static_files(client, path, kind):
    r = client.get(path)
    assert r.status_code == 200, r.text
    assert kind in r.headers["content-type"]


def test_api_js_is_the_one_module_that_knows_the_urls(client):
    assert "/api" in client.get("/static/js/api.js").text
    home = client.get("/static/js/home.js").text
    assert '"/api' not in home and "`/api" not in home and "fetch(" not in home


def test_docs_and_openapi(client):
    assert client.get("/docs").status_code == 200
    spec = client.get("/openapi.json").json()
    assert "/api/systems/{system_id}/derivation" in spec["paths"]
    assert "DerivationOut" in spec["components"]["schemas"]


def test_web_folder_override(tmp_path, monkeypatch):
    (tmp_path / "index.html").write_text("<h1>Lagrange Lab (custom)</h1>")
    monkeypatch.setenv("LAGRANGELAB_WEB", str(tmp_path))
    with TestClient(create_app(Settings.from_env())) as c:
        assert "custom" in c.get("/").text


def test_settings_from_env():
    s = Settings.from_env({})
    assert (s.host, s.port, s.warm) == ("127.0.0.1", 8000, False)
    assert Settings.from_env({}, warm_default=True).warm is True
    assert Settings.from_env({"LAGRANGELAB_WARM": "no"}, warm_default=True).warm is False
    with pytest.raises(ValueError, match="LAGRANGELAB_PORT"):
        Settings.from_env({"LAGRANGELAB_PORT": "eighty"})
    with pytest.raises(ValueError, match="LAGRANGELAB_WARM"):
        Settings.from_env({"LAGRANGELAB_WARM": "maybe"})


def test_warm_up_goes_in_course_order_in_the_background(tmp_path, monkeypatch):
    monkeypatch.setenv("LAGRANGELAB_CACHE", str(tmp_path))
    seen = []
    done = threading.Event()

    def fake_derive(spec, *, cache):
        seen.append(spec.id)
        if len(seen) == 3:
            done.set()
        return derive(spec, cache=False) if spec.id == "falling_mass" else _raise()

    def _raise():
        raise RuntimeError("not derived in this test")

    app = create_app(Settings(warm=True, cache=False))  # cache off: no deriving child
    app.state.derivations = DerivationStore(derive_fn=fake_derive)
    with TestClient(app):
        assert done.wait(60)
    # the systems of lessons 1, 2 and 3 first (each lesson is built right after its system)
    assert seen[:3] == ["spring_pendulum", "inverted_pendulum", "falling_mass"]
    plan = [spec.id for spec, _ in warmup._course_order(app, load_available())]
    assert set(plan) == set(system_ids())  # every system, the YAML ones too
    assert set(module_ids()) < set(plan)
    assert plan[-1] not in {lesson["system"] for lesson in course_of(app).summaries()}

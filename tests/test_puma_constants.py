"""The PUMA 560's abbreviated constants (lesson 14): found by matching, checked independently.

The references are not the matching itself: the abbreviated form with the found constants
is evaluated numerically and compared with the compiled engine's D(q) and g(q) at random
poses; AKB's own modified-DH chain, built from the data file, gives D and g that the same
constants (with AKB's parameters carried into the engine's frames) must reproduce; and
Table A3 pins the values that the two parameter sets should (or should not) reproduce.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from fastapi.testclient import TestClient

import lagrangelab as ll
from lagrangelab.app import Settings, create_app
from lagrangelab.mechanics import puma_constants as pc
from lagrangelab.mechanics.kinematics import com_positions, link_frames, mass_matrix_body_jacobians
from lagrangelab.mechanics.puma_akb import FRAME_SHIFT, akb_chain, akb_names_values, akb_parameters
from lagrangelab.mechanics.puma_comparison import comparison
from lagrangelab.mechanics.puma_tables import ANGLE_SHIFT, NAMES, PRINTED_B, Q
from lagrangelab.numeric.model import compile_model
from lagrangelab.numeric.puma_gravity import abbreviated_gravity
from lagrangelab.systems import puma560

pytestmark = pytest.mark.slow  # the PUMA 560: a cold derivation of tens of seconds

RNG = np.random.default_rng(560)


@pytest.fixture(scope="module")
def puma(derived):
    der = derived("puma560")
    return der, pc.puma_constants(der)  # this run's cache (tests/conftest.py)


@pytest.fixture(scope="module")
def model(puma):
    return compile_model(puma[0])


def _abbreviated(entries, values):
    """The abbreviated entries as numpy functions of the lecture's angles."""
    subs = {sp.Symbol(k): v for k, v in values.items()}
    return {n: sp.lambdify([Q], e.xreplace(subs), "numpy") for n, e in entries.items()}


def test_lecture_angles_are_the_engines_minus_pi_for_joints_2_and_3():
    """AKB's chain and the engine's (with AKB's lengths, base at the shoulder) describe the
    same arm when q_engine = q_lecture + (π, π, π, 0, 0, 0): the transform between the two
    frames of each link is the same at every pose (q1's π only turns the base)."""
    spec = ll.load_system("puma560")
    akb = akb_chain(puma560.data())
    lengths = {sp.Symbol("d1"): 0, sp.Symbol("a2"): 0.4318, sp.Symbol("a3"): 0.0203}
    lengths |= {sp.Symbol("d3"): 0.2435 - 0.0934, sp.Symbol("d4"): 0.4331}
    Fc = [sp.lambdify([Q], F.xreplace(lengths), "numpy") for F in link_frames(spec.chain)]
    Fa = [sp.lambdify([Q], F, "numpy") for F in link_frames(akb)]
    shift = np.array([float(s) for s in FRAME_SHIFT])
    first = None
    for _ in range(5):
        qa = RNG.uniform(-np.pi, np.pi, 6)
        rel = [
            np.linalg.solve(np.asarray(fc(qa + shift), float), np.asarray(fa(qa), float))
            for fc, fa in zip(Fc, Fa, strict=True)
        ]
        if first is None:
            first = rel
        for a, b in zip(first, rel, strict=True):
            np.testing.assert_allclose(a, b, atol=1e-12)
    # the COMs of the two data sets nearly agree too (Corke's d3 is 0.05 mm shorter)
    defaults = {sp.Symbol(k): v for k, v in spec.defaults().items()}
    Pc = [
        sp.lambdify([Q], p.xreplace(lengths).xreplace(defaults), "numpy")
        for p in com_positions(spec.chain)
    ]
    Pa = [sp.lambdify([Q], p, "numpy") for p in com_positions(akb)]
    qa = RNG.uniform(-np.pi, np.pi, 6)
    for k in (1, 2):  # the upper arm and the forearm
        np.testing.assert_allclose(np.ravel(Pc[k](qa + shift)), np.ravel(Pa[k](qa)), atol=2e-3)


def test_abbreviated_form_reproduces_the_engines_D_and_g(puma, model):
    """With the found constants (engine data) the abbreviated entries equal the compiled
    model's D and g at random poses — including the motors' armature on the diagonal."""
    der, consts = puma
    p = der.spec.defaults()
    values = consts.values(p)
    fns = _abbreviated(consts.entries, values)
    shift = np.array([float(s) for s in ANGLE_SHIFT])
    for _ in range(6):
        ql = RNG.uniform(-np.pi, np.pi, 6)
        D = model.mass_matrix(ql + shift, model.params_array(p))
        g = model.gravity(ql + shift, model.params_array(p))
        for name, f in fns.items():
            kind, i, j = pc.ENTRY_INDEX[name]
            want = D[i, j] if kind == "D" else g[i]
            assert float(f(ql)) == pytest.approx(want, rel=1e-9, abs=1e-12), name
        G = abbreviated_gravity(values, ql + shift)
        np.testing.assert_allclose(G, g, rtol=1e-9, atol=1e-12)
    assert consts.equations >= 100
    assert all(consts.span_check.values()) and len(consts.span_check) == 12


def test_akb_parameters_reproduce_akbs_own_chain(puma):
    """AKB's data carried into the engine's names give constants that reproduce D and g of
    AKB's own modified-DH chain (derived here from the data file, no Corke frames)."""
    der, consts = puma
    spec = der.spec
    akb_values, transforms = akb_parameters(spec.chain, puma560.data(), spec.defaults())
    # the rotations between the two frames of a link are signed permutations
    for T in transforms:
        R = np.array(T[:3, :3], float)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        assert set(np.round(np.abs(R).ravel(), 12)) <= {0.0, 1.0}
    chain = akb_chain(puma560.data())
    D = mass_matrix_body_jacobians(chain)
    g = sp.Float(akb_values["g"])
    V = sum(lk.mass * g * p[2] for lk, p in zip(chain.links, com_positions(chain), strict=True))
    G = sp.Matrix([V]).jacobian(Q)
    fD = sp.lambdify([Q], D, "numpy")
    fG = sp.lambdify([Q], G, "numpy")
    fns = _abbreviated(consts.entries, consts.values(akb_values))
    for _ in range(4):
        ql = RNG.uniform(-np.pi, np.pi, 6)
        Dn, Gn = np.asarray(fD(ql), float), np.ravel(fG(ql))
        for name, f in fns.items():
            kind, i, j = pc.ENTRY_INDEX[name]
            want = Dn[i, j] if kind == "D" else Gn[i]
            assert float(f(ql)) == pytest.approx(want, rel=1e-9, abs=1e-12), name


def test_table_a3_comparison_names_the_causes(puma):
    der, consts = puma
    spec = der.spec
    akb, _ = akb_parameters(spec.chain, puma560.data(), spec.defaults())
    rows = {
        r.name: r
        for r in comparison(consts, spec.defaults(), akb, akb_names_values(puma560.data(), 9.81))
    }
    assert len(rows) == 34
    # g1 is the upper arm's and the load's moment: −37.2 N m as printed
    assert rows["g1"].engine == pytest.approx(-37.235, abs=1e-3)
    assert rows["g1"].verdict == "agrees" and rows["g1"].formula_fix == "rz2 → rx2"
    for name in ("I2", "I4", "I5", "I8", "I9", "I12", "I14", "I17", "I23", "g3", "g4", "g5"):
        assert rows[name].verdict == "agrees", name
    for name in ("Im1", "Im2", "Im3"):
        assert rows[name].cause == "motor inertia"
        assert abs(rows[name].akb - rows[name].printed) <= rows[name].uncertainty
    assert rows["g2"].cause == "parameter set"  # link 4's COM on the other side of the wrist
    assert rows["g2"].drivers[0][0] == "ry4"
    assert {n for n, r in rows.items() if r.cause == "not reproduced"} == {"I1", "I3", "I6"}
    assert rows["g4"].formula_fix == "a5 → a3" and rows["I2"].formula_fix == "Ixx2 → Izz2"
    assert rows["g2"].formula_fix == "ry5 → ry3"


def test_lesson_exercise_g1_is_the_matched_constant(puma):
    """The typed answer of exercise puma-g1 is the constant the matching finds."""
    from lagrangelab.content.course import Course

    _, consts = puma
    ex = Course().exercise("puma-g1")
    diff = sp.expand(
        ex.expected
        - consts.expressions["g1"].xreplace(
            {s: sp.Symbol(s.name) for s in consts.expressions["g1"].free_symbols}
        )
    )
    assert diff == 0


# --- the API ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(Settings(warm=False, viewer=False))) as c:
        yield c


def test_constants_endpoint(client, puma):
    r = client.get("/api/systems/puma560/puma-constants")
    assert r.status_code == 200, r.text
    data = r.json()
    names = [c["name"] for c in data["constants"]]
    assert names == list(NAMES)
    row = data["constants"][names.index("g1")]
    assert row["verdict"] == "agrees" and "r_{x2}" in row["expression"]
    assert row["formula"] and row["formula_value"] == pytest.approx(-22.896, abs=1e-3)
    assert [e["name"] for e in data["entries"]][:2] == ["a11", "a12"]
    assert data["implied_gravity"] == pytest.approx(9.80, abs=0.01)
    assert client.get("/api/systems/cartpole/puma-constants").status_code == 404


def test_gravity_endpoint_matches_the_compiled_model(client, model):
    q = [0.1, 0.6, -0.9, 0.2, 0.5, 0.0]
    r = client.post("/api/systems/puma560/puma-gravity", json={"q": q, "points": 31})
    assert r.status_code == 200, r.text
    data = r.json()
    np.testing.assert_allclose(data["engine"], model.gravity(np.array(q)), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(data["abbreviated"], data["engine"], rtol=1e-9, atol=1e-12)
    # Table A3's printed g2 = −8.44 (not −8.74): the printed form is off by ~0.3 N m here
    assert 0.05 < max(abs(a - b) for a, b in zip(data["printed"], data["engine"], strict=True)) < 1
    s = data["sweep"]
    assert s["joint"] == 2 and len(s["angle"]) == 31 and len(s["engine"][0]) == 6
    # the ready pose: only the elbow offset a3 and the upper arm's r_y2 are left
    ready = client.post(
        "/api/systems/puma560/puma-gravity", json={"q": [0, np.pi / 2, -np.pi / 2, 0, 0, 0]}
    ).json()["engine"]
    assert ready[1] == pytest.approx(-0.775, abs=1e-3) and ready[2] == pytest.approx(
        0.249, abs=1e-3
    )


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"q": [0, 0.5]}, "q"),
        ({"q": [0, 7, 0, 0, 0, 0]}, "q"),
        ({"q": [0] * 6, "points": 1}, "points"),
        ({"q": [0] * 6, "points": 10_000}, "points"),
        ({"q": [0] * 6, "joint": 4}, "joint"),
        ({"q": [0] * 6, "params": {"m2": -1}}, "params"),
        ({"q": [0] * 6, "extra": 1}, "extra"),
    ],
)
def test_gravity_endpoint_rejects_bad_input(client, body, field):
    r = client.post("/api/systems/puma560/puma-gravity", json=body)
    assert r.status_code == 422, r.text
    assert field in str(r.json()["detail"][0]["loc"])


# --- Table A5: the Coriolis constants b_ijk ---------------------------------------------------
from lagrangelab.numeric import puma_coriolis as pcor  # noqa: E402


def test_b_split_reproduces_the_engines_coriolis_vector(model):
    """B(q)[q̇q̇] + C_A(q)[q̇²] (AKB's split, built from the Christoffel kernel) equals the
    engine's C(q, q̇) q̇ (a separately compiled kernel) at random states."""
    p = model.params_array(model.der.spec.defaults())
    q = RNG.uniform(-np.pi, np.pi, (8, 6))
    qd = RNG.uniform(-3, 3, (8, 6))
    B, CA = pcor.coriolis_split(model, q, p)
    pairs, squares = pcor.velocity_products(qd)
    split = np.einsum("nip,np->ni", B, pairs) + np.einsum("nij,nj->ni", CA, squares)
    want = np.einsum("nij,nj->ni", model.coriolis_matrix(q, qd, p), qd)
    np.testing.assert_allclose(split, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


def test_b_ijk_is_the_lectures_convention(model):
    """b_ijk = ∂d_ij/∂q_k + ∂d_ik/∂q_j − ∂d_jk/∂q_i (so b112 = ∂d11/∂q2, the lecture's
    first entry), by central differences of the compiled D; q1 and q6 do not enter D,
    which is why the fitting grid holds them at zero."""
    p = model.params_array(model.der.spec.defaults())
    q = RNG.uniform(-np.pi, np.pi, 6)
    h = 1e-5
    dD = np.stack(
        [
            (model.mass_matrix(q + h * e, p) - model.mass_matrix(q - h * e, p)) / (2 * h)
            for e in np.eye(6)
        ]
    )  # dD[k, i, j] = ∂d_ij/∂q_k
    B, _ = pcor.coriolis_split(model, q, p)
    for n, (j, k) in enumerate(pcor.PAIRS):
        j, k = j - 1, k - 1
        want = dD[k, :, j] + dD[j, :, k] - dD[:, j, k]
        np.testing.assert_allclose(B[:, n], want, atol=1e-7)
    np.testing.assert_allclose(B[0, 0], dD[1, 0, 0], atol=1e-7)
    moved = q + np.array([1.3, 0, 0, 0, 0, -0.8])
    np.testing.assert_allclose(pcor.coriolis_split(model, moved, p)[0], B, atol=1e-12)


@pytest.fixture(scope="module")
def coriolis_rows(puma, model):
    der, _ = puma
    spec = der.spec
    akb, _ = akb_parameters(spec.chain, puma560.data(), spec.defaults())
    return pcor.coriolis_comparison(model, spec.defaults(), akb), akb


def test_table_a5_fits_are_the_matched_table_a4_constants(puma, coriolis_rows):
    """Where a printed product comes from one term of Table A4's a11 or a12 alone, the
    fitted constant is that term's derivative: −2 I3 (SC2 in b112 = ∂a11/∂q2), 2 I5 (C223),
    I10 (1 − 2SS23), −2 I12 (C2 S23 in b113), −2 I8 and 2 I13 (S23, C23 in b123) — with the
    constants found by matching D, for both parameter sets. An independent route: the
    matching works on the symbolic D, the fit on the compiled Christoffel symbols."""
    der, consts = puma
    rows, akb = coriolis_rows
    by = {(r.entry, r.factors): r for r in rows}
    relations = {
        ("b112", ("SC2",)): {"I3": -2},
        ("b112", ("C223",)): {"I5": 2},
        ("b112", ("1-2SS23",)): {"I10": 1},
        ("b113", ("C2", "S23")): {"I12": -2},
        ("b123", ("S23",)): {"I8": -2},
        ("b123", ("C23",)): {"I13": 2},
    }
    for params, attr in ((der.spec.defaults(), "engine"), (akb, "akb")):
        values = consts.values(params)
        for key, combo in relations.items():
            want = sum(w * values[n] for n, w in combo.items())
            assert getattr(by[key], attr) == pytest.approx(want, rel=1e-9), (key, attr)


def test_table_a5_every_printed_constant_compared(coriolis_rows):
    """Every readable printed constant of Table A5 is compared; the lines are identified by
    the nearest engine b_ijk (clearly: the runner-up is at least twice as far), and the
    test pins which constants differ beyond their printed rounding."""
    rows, _ = coriolis_rows
    assert len(rows) == sum(len(line.terms) for line in PRINTED_B) == 18
    entries = {r.label: r.entry for r in rows}
    assert entries == {
        "b114": "b112",
        "b116": "b113",
        "b118": "b114",
        "b120": "b314",
        "b122": "b315",
        "b127": "b123",
    }
    for r in rows:
        assert r.distance < 0.2 and r.runner_up[1] > 2 * r.distance, r.entry
        assert r.verdict_akb == ("differs" if abs(r.akb - r.printed) > r.rounding else "agrees")
    agree_akb = {(r.entry, r.factors) for r in rows if r.verdict_akb == "agrees"}
    assert agree_akb == {
        ("b112", ("C223",)),
        ("b112", ("SC23",)),
        ("b112", ("1-2SS23",)),
        ("b113", ("C2", "C23")),
        ("b113", ("SC23",)),
        ("b113", ("1-2SS23",)),
        ("b315", ("C23", "S4")),
    }
    # with the engine's (Corke's) data only the last one still agrees
    assert {(r.entry, r.factors) for r in rows if r.verdict_engine == "agrees"} == {
        ("b315", ("C23", "S4"))
    }
    # b123's C23 constant: printed −7.58e-5, the engine's is a hundred times larger
    c23 = next(r for r in rows if r.entry == "b123" and r.factors == ("C23",))
    assert 90 < c23.akb / c23.printed < 110
    # the garbled factor is said, and read from the exact line
    garbled = [r for r in rows if r.garbled]
    assert [(r.entry, r.factors) for r in garbled] == [("b114", ("C2", "C23", "S4", "S5"))]


def test_fit_does_not_depend_on_the_grid(model):
    """The grid fit is the exact projection: a finer grid gives the same constants."""
    p = model.params_array(model.der.spec.defaults())
    shift = np.array([float(s) for s in ANGLE_SHIFT])
    line = PRINTED_B[0]
    fits = []
    for n in (pcor.GRID_POINTS, pcor.GRID_POINTS + 3):
        ql = pcor.lecture_grid(n)
        B, _ = pcor.coriolis_split(model, ql + shift, p)
        A = pcor._design(line, ql)
        fits.append(np.linalg.lstsq(A, B[:, 0, 0], rcond=None)[0])
    np.testing.assert_allclose(fits[0], fits[1], rtol=1e-10, atol=1e-14)


def test_constants_endpoint_has_table_a5(client):
    data = client.get("/api/systems/puma560/puma-constants").json()
    rows = data["coriolis"]
    assert len(rows) == 18 and data["coriolis_unread"]
    first = rows[0]
    assert first["entry"] == "b112" and first["label"] == "b114"
    assert first["factor"] == "SC_{2}" and first["verdict_akb"] == "differs"
    assert first["printed_text"] == "-2.76" and first["rounding"] == pytest.approx(0.005)
    assert any(r["garbled"] for r in rows)

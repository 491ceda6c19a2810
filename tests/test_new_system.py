"""Adding a system is one new file: a double pendulum written into a folder of its own.

The module below is the whole system — its spec and its 3D look. The registry finds it
through ``$LAGRANGELAB_SYSTEMS`` (no id list, no scene builder, no test list to edit), and
it is derived, drawn and served like a built-in one. Nothing outside ``tmp_path`` is
written.
"""

from __future__ import annotations

import random
import textwrap
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from fastapi.testclient import TestClient
from sympy.parsing.sympy_parser import parse_expr

import lagrangelab as ll
from lagrangelab.app import Settings, create_app
from lagrangelab.scenes import compile_scene, describe
from lagrangelab.systems import (
    UnknownSystem,
    content_systems,
    load_system,
    look_of,
    module_ids,
    system_ids,
)
from lagrangelab.systems.registry import SYSTEMS_ENV

DOUBLE_PENDULUM = '''
"""A double pendulum: two point masses on massless rods, both angles from the downward
vertical (absolute), CCW positive; gravity −y; joint torques τ1 (at the pivot, on θ1) and
τ2 (on θ2)."""

from __future__ import annotations

import sympy as sp

from lagrangelab.mechanics.results import Derivation
from lagrangelab.mechanics.spec import Body, Coordinate, Input, Parameter, SystemSpec
from lagrangelab.systems.look import (
    JOINT, LINK, MASS, ZERO3, Drag, Look, SegmentSpec, Shape, aside, body, body_frame,
    gravity_arrow, point_radius, sym, vec3,
)


def spec() -> SystemSpec:
    th1, th2 = sp.symbols("theta1 theta2")
    m1, m2, l1, l2, g = sp.symbols("m1 m2 l1 l2 g")
    z = sp.Integer(0)
    p1 = (l1 * sp.sin(th1), -l1 * sp.cos(th1), z)
    p2 = (p1[0] + l2 * sp.sin(th2), p1[1] - l2 * sp.cos(th2), z)
    return SystemSpec(
        id="double_pendulum",
        title="Double pendulum",
        description="Two point masses on massless rods, angles from the downward vertical.",
        coordinates=(
            Coordinate("theta1", r"\\theta_1", "rad", "upper rod from the downward vertical"),
            Coordinate("theta2", r"\\theta_2", "rad", "lower rod from the downward vertical"),
        ),
        parameters=(
            Parameter("m1", "m_1", 1.0, 0.01, 10.0, "kg", "upper mass", positive=True),
            Parameter("m2", "m_2", 1.0, 0.01, 10.0, "kg", "lower mass", positive=True),
            Parameter("l1", r"\\ell_1", 1.0, 0.05, 3.0, "m", "upper rod", positive=True),
            Parameter("l2", r"\\ell_2", 0.7, 0.05, 3.0, "m", "lower rod", positive=True),
            Parameter("g", "g", 9.81, 0.0, 30.0, "m/s^2", "gravitational acceleration"),
        ),
        inputs=(
            Input("tau1", r"\\tau_1", "N m", "torque on the upper rod", min=-20, max=20),
            Input("tau2", r"\\tau_2", "N m", "torque on the lower rod", min=-10, max=10),
        ),
        bodies=(Body("bob1", m1, p1), Body("bob2", m2, p2)),
        gravity=g,
        up=(0.0, 1.0, 0.0),
    )


def look(der: Derivation) -> Look:
    s = der.spec
    b1, b2 = body(s, "bob1"), body(s, "bob2")
    reach = 1.3 * (s.parameter("l1").default + s.parameter("l2").default)
    return Look(
        frames=(body_frame(s, "bob1"), body_frame(s, "bob2")),
        segments=(
            SegmentSpec("rod1", ZERO3, vec3(*b1.position)),
            SegmentSpec("rod2", vec3(*b1.position), vec3(*b2.position)),
        ),
        shapes=(
            Shape("pivot", "", "cylinder", (0.03, 0.08), JOINT, role="joint"),
            Shape("rod", "rod1", "rod", (0.012,), LINK),
            Shape("rod", "rod2", "rod", (0.012,), LINK),
            Shape("ball", "bob1", "sphere", (point_radius(sym(s, "m1")),), MASS, role="mass"),
            Shape("ball", "bob2", "sphere", (point_radius(sym(s, "m2")),), MASS, role="mass"),
        ),
        arrows=(gravity_arrow(s, aside((0.0, 0.0, 0.0), reach, True)),),
        trace=vec3(*b2.position),
        drags=(
            Drag("bob2/ball", vec3(*b2.position), (0, 1)),
            Drag("bob1/ball", vec3(*b1.position), (0,)),
        ),
        reach=reach,
        planar=True,
    )
'''


@pytest.fixture
def folder(tmp_path, monkeypatch) -> Path:
    """A folder of system modules holding the double pendulum, named by the variable."""
    systems = tmp_path / "systems"
    systems.mkdir()
    (systems / "double_pendulum.py").write_text(textwrap.dedent(DOUBLE_PENDULUM))
    monkeypatch.setenv(SYSTEMS_ENV, str(systems))
    monkeypatch.setenv("LAGRANGELAB_CACHE", str(tmp_path / "cache"))
    return systems


def textbook_equations(spec) -> sp.Matrix:
    """The double pendulum's Lagrange equations, absolute angles from the downward vertical
    (e.g. Goldstein §1.6; Taylor, Classical Mechanics, Problem 11.27 times l1, l2)."""
    th1, th2 = spec.q
    w1, w2 = spec.q_dot
    a1, a2 = spec.q_ddot
    m1, m2, l1, l2, g = (spec.parameter(n).symbol for n in ("m1", "m2", "l1", "l2", "g"))
    d = th1 - th2
    return sp.Matrix(
        [
            (m1 + m2) * l1**2 * a1
            + m2 * l1 * l2 * sp.cos(d) * a2
            + m2 * l1 * l2 * sp.sin(d) * w2**2
            + (m1 + m2) * g * l1 * sp.sin(th1),
            m2 * l2**2 * a2
            + m2 * l1 * l2 * sp.cos(d) * a1
            - m2 * l1 * l2 * sp.sin(d) * w1**2
            + m2 * g * l2 * sp.sin(th2),
        ]
    )


def names_of(spec) -> dict[str, sp.Symbol]:
    return {s.name: s for s in (*spec.q, *spec.q_dot, *spec.q_ddot, *spec.params, *spec.u)}


def equal_at_random_points(a: sp.Matrix, b: sp.Matrix, spec, points: int = 5) -> bool:
    """a = b as functions (DESIGN.md: compared by evaluation, never by simplifying)."""
    rng = random.Random(17)
    syms = list(names_of(spec).values())
    for _ in range(points):
        at = {s: sp.Float(rng.uniform(-2.0, 2.0), 30) for s in syms}
        diff = (sp.Matrix(a) - sp.Matrix(b)).xreplace(at).evalf(30)
        if max(abs(complex(x)) for x in diff) > 1e-20:
            return False
    return True


def test_the_registry_finds_a_module_of_an_extra_folder(folder):
    assert "double_pendulum" in module_ids()
    assert module_ids()[-1] == "double_pendulum"  # no ORDER: after the course's systems
    assert "double_pendulum" in system_ids()
    assert load_system("double_pendulum").id == "double_pendulum"
    assert load_system("double_pendulum") is load_system("double_pendulum")  # cached
    assert look_of("double_pendulum") is not None
    # nothing was written next to the built-in systems
    package = Path(ll.systems.__file__).parent
    assert not (package / "double_pendulum.py").exists()


def test_without_the_variable_there_is_no_double_pendulum(folder, monkeypatch):
    monkeypatch.delenv(SYSTEMS_ENV)
    assert "double_pendulum" not in module_ids()
    with pytest.raises(UnknownSystem):
        load_system("double_pendulum")


def test_its_derivation_is_the_textbook_double_pendulum(folder):
    spec = load_system("double_pendulum")
    der = ll.derive(spec, cache=False)
    tau = sp.Matrix(spec.u)
    lhs, rhs = der.equations, der.input_matrix * tau  # D q̈ + C q̇ + g = B u
    assert equal_at_random_points(lhs - rhs, textbook_equations(spec) - tau, spec)
    # and the parts: D and g as printed (C q̇ is the rest)
    th1, th2 = spec.q
    m1, m2, l1, l2, g = spec.params
    D = sp.Matrix(
        [
            [(m1 + m2) * l1**2, m2 * l1 * l2 * sp.cos(th1 - th2)],
            [m2 * l1 * l2 * sp.cos(th1 - th2), m2 * l2**2],
        ]
    )
    assert equal_at_random_points(der.mass_matrix, D, spec)
    gravity = sp.Matrix([(m1 + m2) * g * l1 * sp.sin(th1), m2 * g * l2 * sp.sin(th2)])
    assert equal_at_random_points(der.gravity, gravity, spec)


def test_a_wrong_double_pendulum_is_told_apart(folder):
    """The comparison can fail: the textbook form with m2 for (m1 + m2) is not equal."""
    spec = load_system("double_pendulum")
    der = ll.derive(spec, cache=False)
    m1 = spec.parameter("m1").symbol
    wrong = textbook_equations(spec).xreplace({m1: 0})
    assert not equal_at_random_points(der.equations, wrong, spec)


def test_its_scene_is_drawn_from_its_own_look(folder):
    spec = load_system("double_pendulum")
    der = ll.derive(spec, cache=False)
    desc = describe(der)
    assert desc.system_id == "double_pendulum" and desc.look.planar
    assert [s.key for s in desc.look.shapes] == [
        "pivot",
        "rod1/rod",
        "rod2/rod",
        "bob1/ball",
        "bob2/ball",
    ]
    scene = compile_scene(desc)
    th = np.array([[0.4, -0.9]])
    params = [spec.defaults()[p.name] for p in spec.parameters]
    pose = scene.pose(th, np.zeros((1, 2)), np.zeros((1, 2)), params).row(0)
    l1, l2 = spec.defaults()["l1"], spec.defaults()["l2"]
    bob1 = np.array([l1 * np.sin(0.4), -l1 * np.cos(0.4), 0.0])
    bob2 = bob1 + np.array([l2 * np.sin(-0.9), -l2 * np.cos(-0.9), 0.0])
    np.testing.assert_allclose(pose.frames["bob2"][0], bob2, atol=1e-12)
    assert pose.segments["rod2"][2] == pytest.approx(l2)
    np.testing.assert_allclose(pose.trace, bob2, atol=1e-12)
    # dragging the lower bob to a reachable point solves both angles
    target = bob1 * 0.5 + np.array([0.3, -0.8, 0.0])
    q = scene.solve_drag("bob2/ball", target, [0.1, 0.1], params)
    np.testing.assert_allclose(scene.drag_point("bob2/ball", q, params), target, atol=1e-5)


def test_its_page_and_api_serve_it(folder):
    with TestClient(create_app(Settings(warm=False))) as client:
        r = client.get("/api/systems")
        assert r.status_code == 200, r.text
        listed = {s["id"]: s for s in r.json()}
        assert "double_pendulum" in listed
        assert [c["name"] for c in listed["double_pendulum"]["coordinates"]] == [
            "theta1",
            "theta2",
        ]
        r = client.get("/api/systems/double_pendulum/derivation")
        assert r.status_code == 200, r.text
        spec = load_system("double_pendulum")
        names = names_of(spec)
        equations = r.json()["results"]["equations"]
        lhs = sp.Matrix([parse_expr(text, local_dict=names) for text in equations["expr"]])
        rhs = sp.Matrix([parse_expr(text, local_dict=names) for text in equations["rhs"]])
        tau = sp.Matrix(spec.u)
        assert equal_at_random_points(lhs - rhs, textbook_equations(spec) - tau, spec)
        r = client.get("/systems/double_pendulum")
        assert r.status_code == 200, r.text
        assert client.get("/systems/triple_pendulum").status_code == 404


def test_a_module_whose_spec_has_another_id_is_refused(folder):
    text = (folder / "double_pendulum.py").read_text()
    (folder / "swing.py").write_text(text)
    with pytest.raises(ValueError, match=r"swing\.py makes a system with id 'double_pendulum'"):
        load_system("swing")


def test_helpers_of_the_folder_are_not_systems(folder):
    (folder / "_shared.py").write_text("def spec():\n    raise AssertionError('not a system')\n")
    (folder / "notes.py").write_text("TITLE = 'no spec here'\n")
    ids = module_ids()
    assert "_shared" not in ids and "notes" not in ids
    assert "double_pendulum" in ids


def test_an_edited_module_is_read_again(folder):
    first = load_system("double_pendulum")
    path = folder / "double_pendulum.py"
    path.write_text(
        path.read_text()
        .replace('"lower rod", positive', '"lower rod, longer", positive')
        .replace("0.7, 0.05", "0.75, 0.05")
    )
    again = load_system("double_pendulum")
    assert again is not first
    assert (first.defaults()["l2"], again.defaults()["l2"]) == (0.7, 0.75)


def test_a_module_shadows_a_yaml_system_of_the_same_id(folder):
    assert "spring_pendulum" in content_systems()  # a YAML system of the course
    text = (folder / "double_pendulum.py").read_text()
    (folder / "spring_pendulum.py").write_text(
        text.replace('"double_pendulum"', '"spring_pendulum"')
    )
    assert "spring_pendulum" in module_ids()
    assert "spring_pendulum" not in content_systems()
    assert system_ids().count("spring_pendulum") == 1
    assert load_system("spring_pendulum").title == "Double pendulum"

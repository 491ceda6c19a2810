"""Bad user-supplied specs raise a SpecError that names the problem (never a crash)."""

from __future__ import annotations

import pytest
import sympy as sp

from lagrangelab.mechanics import Coordinate, Parameter, SpecError, SystemSpec, derive

x, x_dot, y, y_dot = sp.symbols("x x_dot y y_dot")
m, k = sp.symbols("m k")
PARAMS = (
    Parameter("m", "m", 1.0, 0.1, 10.0, "kg", positive=True),
    Parameter("k", "k", 1.0, 0.0, 10.0, "N/m"),
)


def make(**kw):
    base = dict(
        id="oscillator",
        title="Oscillator",
        coordinates=(Coordinate("x", "x", "m"),),
        parameters=PARAMS,
        kinetic=m * x_dot**2 / 2,
        potential=k * x**2 / 2,
    )
    base.update(kw)
    return SystemSpec(**base)


def test_a_correct_spec_derives():
    der = derive(make(), cache=False)
    assert der.mass_matrix == sp.Matrix([[m]])


def test_velocity_dependent_potential_is_rejected():
    with pytest.raises(SpecError, match="potential energy V depends on velocities"):
        make(potential=k * x**2 / 2 + m * x_dot)


def test_kinetic_energy_not_quadratic_in_velocities_is_rejected():
    with pytest.raises(SpecError, match=r"not quadratic.*not of degree 0, 1 or 2"):
        derive(make(kinetic=m * x_dot**4), cache=False)
    # a part linear in the rate is a gyroscopic term now (zero here: a constant aᵀ q̇)
    der = derive(make(kinetic=m * x_dot**2 / 2 + m * x_dot), cache=False)
    assert der.kinetic_parts is not None and der.gyroscopic.is_zero_matrix


def test_parameter_without_a_range_is_rejected():
    bad = (Parameter("m", "m", 1.0, None, 10.0, "kg"), PARAMS[1])  # type: ignore[arg-type]
    with pytest.raises(SpecError, match=r"parameter 'm' needs a numeric min"):
        make(parameters=bad)


def test_default_outside_its_range_is_rejected():
    bad = (Parameter("m", "m", 20.0, 0.1, 10.0, "kg"), PARAMS[1])
    with pytest.raises(SpecError, match=r"default 20.0 is outside its range \[0.1, 10.0\]"):
        make(parameters=bad)


def test_undeclared_coordinate_is_rejected():
    with pytest.raises(SpecError, match=r"undeclared symbol.*y_dot"):
        make(kinetic=m * (x_dot**2 + y_dot**2) / 2)


def test_undeclared_parameter_is_rejected():
    with pytest.raises(SpecError, match=r"undeclared symbol.*c"):
        make(potential=sp.Symbol("c") * x**2)


def test_names_declared_twice_are_rejected():
    with pytest.raises(SpecError, match="declared twice"):
        make(coordinates=(Coordinate("x", "x", "m"), Coordinate("x", "x", "m")))


def test_energy_missing_or_given_twice_is_rejected():
    with pytest.raises(SpecError, match="either directly"):
        make(kinetic=None)


def test_input_power_must_be_linear_in_velocity():
    from lagrangelab.mechanics import Input

    f = sp.Symbol("f")
    spec = make(inputs=(Input("f", "f", "N"),), power=f * x_dot**2)
    with pytest.raises(SpecError, match="linear in the velocities"):
        derive(spec, cache=False)

"""Shared helpers for the built-in system modules: parameters and planar rotations."""

from __future__ import annotations

import sympy as sp

from ..mechanics.spec import Parameter

G_EARTH = 9.81


def mass(name: str, latex: str, default: float, description: str, hi: float = 50.0):
    return Parameter(name, latex, default, 0.001, hi, "kg", description, positive=True)


def length(name: str, latex: str, default: float, description: str, hi: float = 3.0):
    return Parameter(name, latex, default, 0.001, hi, "m", description, positive=True)


def inertia(name: str, latex: str, default: float, description: str, hi: float = 5.0):
    return Parameter(name, latex, default, 1e-6, hi, "kg m^2", description, positive=True)


def gravity(default: float = G_EARTH) -> Parameter:
    return Parameter("g", "g", default, 0.0, 30.0, "m/s^2", "gravitational acceleration")


def rot_z(angle: sp.Expr) -> sp.Matrix:
    """``R_z(angle)``: rotation about +z (out of the page for planar systems)."""
    c, s = sp.cos(angle), sp.sin(angle)
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])

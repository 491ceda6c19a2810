"""Symbolic core (sympy only): specs, kinematics, the Lagrangian derivation, properties."""

from .lagrange import derive, derive_uncached
from .results import Check, Derivation, Step
from .spec import (
    Body,
    Coordinate,
    Input,
    Parameter,
    RegressorForm,
    SpecError,
    SystemSpec,
    power_of_force,
)

__all__ = [
    "Body",
    "Check",
    "Coordinate",
    "Derivation",
    "Input",
    "Parameter",
    "RegressorForm",
    "SpecError",
    "Step",
    "SystemSpec",
    "derive",
    "derive_uncached",
    "power_of_force",
]

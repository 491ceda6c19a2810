"""Pydantic models of the HTTP API: the contract of DESIGN.md, as OpenAPI shows it at ``/docs``.

The routes build plain dicts with :mod:`lagrangelab.export`; these models validate them on
the way out and document every field. Result models allow extra fields, so the engine can
add a quantity without breaking a client that ignores it.

Every number a request carries has a finite range, checked here: a 422 names the field
(``loc``) and says its range, for ``1e300``, ``NaN``, ``Infinity`` (Python's JSON reader
takes them) and integers too large for a float alike. The state's ranges are wide but
finite, so that nothing downstream overflows a double:

=================================  ========================  ===========================
field                              range                     unit
=================================  ========================  ===========================
coordinates ``q``, ``q0``, ``q*``  ``|q| ≤ 1e6``             rad or m
velocities ``qd``, ``qd0``         ``|q̇| ≤ 1e6``             rad/s or m/s
accelerations ``qdd``              ``|q̈| ≤ 1e9``             rad/s² or m/s²
generalized forces ``tau``         ``|τ| ≤ 1e9``             N m or N
parameters ``params``              the system's ``[min, max]`` (``GET /api/systems/{id}``)
=================================  ========================  ===========================

>>> from pydantic import TypeAdapter, ValidationError
>>> TypeAdapter(CoordinateValue).validate_python(0.5)
0.5
>>> try:
...     TypeAdapter(CoordinateValue).validate_python(float("nan"))
... except ValidationError as e:
...     print(e.errors()[0]["msg"])
Value error, must be a finite number in [-1e+06, 1e+06] (rad or m); got nan
"""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, BeforeValidator, Field

__all__ = [
    "AccelerationValue",
    "CoordinateValue",
    "Coordinates",
    "ErrorOut",
    "ForceValue",
    "ParamValue",
    "Params",
    "Velocities",
    "VelocityValue",
    "integer",
    "real",
]

COORDINATE_LIMIT = 1e6
VELOCITY_LIMIT = 1e6
ACCELERATION_LIMIT = 1e9
FORCE_LIMIT = 1e9


def _as_number(x: Any) -> Any:
    """An integer too large for a float (``10**400`` in the JSON) becomes ±inf, which the
    range check then refuses with the range, instead of a bare 'not a valid number'."""
    if isinstance(x, int) and not isinstance(x, bool):
        try:
            return float(x)
        except OverflowError:
            return math.inf if x > 0 else -math.inf
    return x


def _interval(lo: float, hi: float, unit: str, lo_open: bool) -> str:
    return f"{'(' if lo_open else '['}{lo:g}, {hi:g}]" + (f" ({unit})" if unit else "")


def real(lo: float, hi: float, unit: str = "", *, lo_open: bool = False) -> Any:
    """A float in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``) whose 422 says the range.

    NaN, ±Infinity and numbers outside the range all get the same message; OpenAPI shows
    the range as ``minimum`` / ``maximum``.
    """
    where = _interval(lo, hi, unit, lo_open)

    def check(x: float) -> float:
        inside = (lo < x if lo_open else lo <= x) and x <= hi  # False for NaN
        if not (math.isfinite(x) and inside):
            raise ValueError(f"must be a finite number in {where}; got {x:g}")
        return x

    bounds = {"exclusiveMinimum" if lo_open else "minimum": lo, "maximum": hi}
    return Annotated[
        float, BeforeValidator(_as_number), AfterValidator(check), Field(json_schema_extra=bounds)
    ]


def integer(lo: int, hi: int) -> Any:
    """An int in ``[lo, hi]`` whose 422 says the range (for 1e300, NaN and 10**400 too)."""
    where = f"[{lo}, {hi}]"

    def before(x: Any) -> Any:
        if isinstance(x, float) and not (math.isfinite(x) and x.is_integer() and lo <= x <= hi):
            raise ValueError(f"must be an integer in {where}; got {x:g}")
        return x

    def check(x: int) -> int:
        if not lo <= x <= hi:
            # str() of a huge int is slow (and refused past 4300 digits): say its size
            shown = (
                f"{x}"
                if abs(x) < 10**15
                else f"~{'-' if x < 0 else ''}1e{int(x.bit_length() * 0.30103)}"
            )
            raise ValueError(f"must be an integer in {where}; got {shown}")
        return x

    return Annotated[
        int,
        BeforeValidator(before),
        AfterValidator(check),
        Field(json_schema_extra={"minimum": lo, "maximum": hi}),
    ]


CoordinateValue = real(-COORDINATE_LIMIT, COORDINATE_LIMIT, "rad or m")
VelocityValue = real(-VELOCITY_LIMIT, VELOCITY_LIMIT, "rad/s or m/s")
AccelerationValue = real(-ACCELERATION_LIMIT, ACCELERATION_LIMIT, "rad/s² or m/s²")
ForceValue = real(-FORCE_LIMIT, FORCE_LIMIT, "N m or N")
ParamValue = Annotated[
    float,
    BeforeValidator(_as_number),
    Field(description="inside the system's [min, max], checked against its spec"),
]
"""A parameter's value: any number gets through here, NaN and ±inf included, because
only the system's spec knows the range the 422 must name (``check_params`` does)."""

Params = dict[str, ParamValue]
Coordinates = list[CoordinateValue]
Velocities = list[VelocityValue]


class ErrorOut(BaseModel):
    """An error with a sentence saying what went wrong and what is allowed."""

    detail: str = Field(examples=["unknown system 'x'; known systems: falling_mass, …"])

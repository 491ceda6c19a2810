"""A request's numbers checked against its system: what a schema cannot know.

The schemas (:mod:`..schemas.common`) bound every number; only the system knows its
parameters' ranges and how many coordinates it has, and what its declaration implies: a
model with a pose map (the free body, ``has_pose_map``) has a quaternion in q that must not
be zero, and is integrated on SO(3), never by the midpoint rule. Every check answers 422
naming the field (:func:`..errors.invalid_body`), as does :func:`input_error` for an input
the simulation refused.

>>> from lagrangelab.systems import load_system
>>> spec = load_system("planar_elbow")
>>> check_params(spec, {"m2": 2.0})["m2"]
2.0
>>> try:
...     check_vector("q", [0.1], spec.n, "q1, q2")
... except Exception as e:
...     print(e)
body.q: q must have 2 entries (q1, q2); got 1
"""

from __future__ import annotations

import numpy as np

from ...mechanics import SystemSpec
from ...numeric.inputs import InputError
from ...numeric.model import CompiledModel
from ..errors import InvalidInput, invalid_body

__all__ = [
    "check_integrator",
    "check_params",
    "check_q0",
    "check_resume",
    "check_vector",
    "input_error",
]


def check_params(spec: SystemSpec, params: dict[str, float] | None) -> dict[str, float]:
    """Every parameter's value: the defaults, with ``params`` in; unknown names, values
    outside [min, max] and non-positive masses → 422."""
    out = spec.defaults()
    for name, value in (params or {}).items():
        try:
            p = spec.parameter(name)
        except KeyError:
            known = ", ".join(x.name for x in spec.parameters)
            raise invalid_body(
                ["params", name], f"unknown parameter {name!r}; known: {known}"
            ) from None
        if not p.min <= value <= p.max or (p.positive and value <= 0):
            unit = f" {p.unit}" if p.unit else ""
            raise invalid_body(
                ["params", name],
                f"{name} must be in [{p.min:g}, {p.max:g}]{unit}"
                + (" and > 0" if p.positive else "")
                + f"; got {value:g}",
            )
        out[name] = float(value)
    return out


def check_vector(name: str, value: list[float] | None, size: int, what: str) -> np.ndarray | None:
    """``value`` as an array of ``size`` floats (``None`` stays ``None``); another length
    → 422 that says the length and ``what`` the entries are."""
    if value is None:
        return None
    if len(value) != size:
        raise invalid_body([name], f"{name} must have {size} entries ({what}); got {len(value)}")
    return np.asarray(value, float)


def _check_quaternion(model: CompiledModel, q: np.ndarray, loc: list[str]) -> None:
    """422 at ``loc`` when the model has a pose map and its quaternion (q after the COM
    position p, as ``CompiledModel.normalize`` reads it) is zero: it has no direction."""
    if model.has_pose_map and np.linalg.norm(q[3:7]) < 1e-9:
        raise invalid_body(loc, "the quaternion (qw, qx, qy, qz) must not be zero")


def check_q0(model: CompiledModel, q0: list[float] | None) -> np.ndarray | None:
    """``q0`` of the model's length; for a free body its quaternion not zero; else 422."""
    q = check_vector("q0", q0, model.nq, ", ".join(model.coordinate_names))
    if q is not None:
        _check_quaternion(model, q, ["q0"])
    return q


def check_integrator(model: CompiledModel, integrator: str) -> None:
    """422 at ``integrator`` for the midpoint rule where it does not apply: a model with a
    pose map (integrated on SO(3)) or one not in the natural form."""
    if integrator != "midpoint":
        return
    if model.has_pose_map:
        raise invalid_body(["integrator"], "the free body is integrated on SO(3): use rk4 or rk45")
    if not model.natural_form:
        raise invalid_body(["integrator"], model.MIDPOINT_REFUSAL)


def check_resume(
    model: CompiledModel, q: list[float], qd: list[float], t: float
) -> tuple[np.ndarray, np.ndarray, float]:
    """The state a rebuilt session carries on from; 422 at ``resume.q`` or ``resume.qd``
    when a length is wrong (or the quaternion zero)."""
    for key, value, size, names in (
        ("q", q, model.nq, model.coordinate_names),
        ("qd", qd, model.n, model.velocity_names),
    ):
        if len(value) != size:
            raise invalid_body(
                ["resume", key],
                f"resume.{key} must have {size} entries ({', '.join(names)}); got {len(value)}",
            )
    q_arr = np.asarray(q, float)
    _check_quaternion(model, q_arr, ["resume", "q"])
    return q_arr, np.asarray(qd, float), float(t)


def input_error(exc: Exception) -> InvalidInput:
    """The 422 of an ``input`` the simulation refused: the field it names, or the input."""
    if isinstance(exc, InputError):
        return invalid_body(["input", exc.field], str(exc))
    return invalid_body(["input"], f"malformed input: {exc}")

"""A request's numbers checked against its system: what a schema cannot know.

The schemas (:mod:`..schemas.common`) bound every number; only the system knows its
parameters' ranges and how many coordinates it has. Both checks answer 422 naming the
field (:func:`..errors.invalid_body`).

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
from ..errors import invalid_body

__all__ = ["check_params", "check_vector"]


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

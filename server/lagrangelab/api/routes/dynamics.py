"""``/api/systems/{id}/dynamics`` and ``/simulate``: numbers from the compiled equations.

Validation answers 422 ``{detail: [{loc, msg}]}`` naming the field and the allowed range:
arrays of the coordinate count, finite numbers in the state's ranges of
:mod:`lagrangelab.api.schemas` (``|q|, |q̇| ≤ 1e6``, ``|q̈|, |τ| ≤ 1e9``), parameters
inside their declared ranges (masses and inertias > 0), ``1e-6 ≤ dt ≤ 0.05``,
``0 < duration ≤ 60 s``, at most 600 000 steps and 5 000 returned samples. A simulation
that blows up returns what it has with a ``warning``; a state whose dynamics overflow a
double is a 422 (never a 500).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from fastapi import APIRouter, Request

from ...numeric.inputs import InputError, make_input
from ...numeric.model import CompiledModel, SingularMassMatrix
from ...numeric.simulate import simulate
from ..deps import HeavyDep, SystemDep
from ..errors import invalid_body
from ..schemas.common import (
    ErrorOut,
)
from ..schemas.dynamics import (
    MAX_STEPS,
    DynamicsIn,
    DynamicsOut,
    SimulateIn,
    SimulateOut,
)
from ..services.models import MODELS
from ..services.validation import check_integrator, check_params, check_q0, check_vector

router = APIRouter(prefix="/systems", tags=["dynamics"])


ERRORS = {
    404: {"model": ErrorOut, "description": "unknown system id"},
    422: {"description": "a field is missing, has the wrong length or is out of range"},
}


def _names(model: CompiledModel, velocities: bool = False) -> str:
    return ", ".join(model.velocity_names if velocities else model.coordinate_names)


def _lists(x) -> Any:
    return np.asarray(x, float).tolist()


@router.post(
    "/{system_id}/dynamics",
    response_model=DynamicsOut,
    responses=ERRORS,
    summary="D, C, g at a state; forward or inverse dynamics",
)
def dynamics(spec: SystemDep, body: DynamicsIn) -> dict[str, Any]:
    """Evaluate D(q), C(q, q̇), g(q), B(q) and the energies at one state; with ``qdd`` also
    τ = D q̈ + C q̇ + g, with ``tau`` also q̈ = D⁻¹(τ − C q̇ − g)."""
    model = MODELS.get(spec)
    p = model.params_array(check_params(spec, body.params))
    q = check_vector("q", body.q, model.nq, _names(model))
    qd = check_vector("qd", body.qd, model.n, _names(model, True))
    qdd = check_vector("qdd", body.qdd, model.n, "accelerations")
    tau = check_vector("tau", body.tau, model.n, "generalized forces")
    q = model.normalize(q)
    try:
        with np.errstate(over="raise", invalid="raise"):
            out = _evaluate(model, q, qd, qdd, tau, p)
    except SingularMassMatrix as exc:
        raise invalid_body(["params"], str(exc)) from exc
    except (ArithmeticError, ValueError):  # numpy's and math's overflow and domain errors
        out = None
    if out is None:
        raise invalid_body(
            ["q" if np.abs(q).max(initial=0) > np.abs(qd).max(initial=0) else "qd"],
            "the state is too large: its dynamics overflow a double (the fields' ranges "
            "allow |q|, |qd| ≤ 1e6 and |qdd|, |tau| ≤ 1e9; so large a state and parameters "
            "together are beyond them)",
        )
    return out


def _evaluate(model: CompiledModel, q, qd, qdd, tau, p) -> dict[str, Any] | None:
    """The dynamics route's numbers, or ``None`` if any is not finite."""
    T, V = model.energies(q, qd, p)
    out: dict[str, Any] = {
        "mass_matrix": model.mass_matrix(q, p),
        "coriolis_matrix": model.coriolis_matrix(q, qd, p),
        "gravity": model.gravity(q, p),
        "input_matrix": model.input_matrix(q, p),
        "bias": model.bias(q, qd, p),
        "kinetic_energy": T,
        "potential_energy": V,
    }
    if qdd is not None:
        out["tau"] = model.inverse_dynamics(q, qd, qdd, p)
    if tau is not None:
        out["qdd"] = model.forward_dynamics(q, qd, tau, p)
    if not all(np.all(np.isfinite(x)) for x in out.values()):
        return None
    return {k: float(x) if np.ndim(x) == 0 else _lists(x) for k, x in out.items()}


@router.post(
    "/{system_id}/simulate",
    response_model=SimulateOut,
    responses=ERRORS,
    dependencies=[HeavyDep],
    summary="Simulate from an initial state",
)
def simulate_route(spec: SystemDep, body: SimulateIn, request: Request) -> dict[str, Any]:
    """Integrate the equations of motion from (q0, q̇0); returns at most ``samples`` samples
    of t, q, q̇, T, V, the input power and its work. A blow-up stops the run early and
    says so in ``warning``."""
    model = MODELS.get(spec)
    params = check_params(spec, body.params)
    q0 = model.normalize(check_q0(model, body.q0))
    qd0 = check_vector("qd0", body.qd0, model.n, _names(model, True))
    check_integrator(model, body.integrator)
    steps = math.ceil(body.duration / body.dt - 1e-9)
    if steps > MAX_STEPS:
        raise invalid_body(
            ["dt"],
            f"duration / dt = {steps} steps is above the cap of {MAX_STEPS}; "
            "use a larger dt or a shorter duration",
        )
    max_work = request.app.state.settings.max_work
    if steps * model.n > max_work:  # the work of a step grows with the coordinates
        most = max_work // model.n * body.dt
        raise invalid_body(
            ["duration"],
            f"duration / dt × {model.n} degrees of freedom = {steps * model.n} is above the "
            f"cap of {max_work} (steps × degrees of freedom): for {spec.id} at dt = "
            f"{body.dt:g} s, duration may be at most {most:g} s; use a larger dt or a "
            "shorter duration",
        )
    try:
        make_input(model, body.input, params)
    except InputError as exc:
        raise invalid_body(["input", exc.field], str(exc)) from exc
    except (TypeError, ValueError) as exc:
        raise invalid_body(["input"], f"malformed input: {exc}") from exc
    try:
        tr = simulate(
            model,
            q0,
            qd0,
            body.duration,
            body.dt,
            params=params,
            integrator=body.integrator,
            input=body.input,
            max_samples=body.samples,
        )
    except ValueError as exc:  # an initial state whose energy overflows a double
        raise invalid_body(["qd0"], str(exc)) from exc
    return {
        "t": _lists(tr.t),
        "q": _lists(tr.q),
        "qd": _lists(tr.qd),
        "kinetic_energy": _lists(tr.kinetic_energy),
        "potential_energy": _lists(tr.potential_energy),
        "power": _lists(tr.power),
        "work": _lists(tr.work),
        "u": _lists(tr.u),
        "energy_drift": tr.energy_drift() if len(tr.t) > 1 else 0.0,
        "integrator": tr.integrator,
        "dt": tr.dt,
        "warning": tr.warning,
    }

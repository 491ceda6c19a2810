"""What the identify widget needs beside the numbers of :mod:`lagrangelab.numeric.identify`:
the model of a system that can be identified (else 422), the titles and sizes of its
parametrizations θ, the base set's merges as LaTeX sentences, and the simulated
experiments, kept (the last 16) so that moving the noise slider re-uses one."""

from __future__ import annotations

import threading
from collections import OrderedDict

import sympy as sp

from ...numeric.identify import Experiment, excite, forms_of
from ...numeric.model import CompiledModel
from ..errors import InvalidInput
from .models import MODELS

__all__ = ["experiment", "identifiable_model", "relations", "size", "titles"]


def titles(model: CompiledModel) -> dict[str, str]:
    """The title of each parametrization θ the model offers, by its name."""
    der = model.der
    out = {"base": "the minimal base set", "monomials": "every product of parameters"}
    out.update({f.name: f.title for f in der.regressor_forms})
    return out


def size(model: CompiledModel, form: str) -> int:
    """The number of θ_j of the parametrization ``form``."""
    der = model.der
    if form == "base":
        return len(der.base.theta)
    if form == "monomials":
        return len(der.regressor.theta)
    return next(len(f.theta) for f in der.regressor_forms if f.name == form)


def identifiable_model(spec) -> CompiledModel:
    """The compiled model of a system that can be identified: coordinates and their rates,
    one torque or force per joint (B = I) and a symbolic regressor; 422 otherwise."""
    if spec.kind != "lagrangian":
        raise InvalidInput(["path", "system_id"], f"{spec.id} has no regressor in coordinates")
    model = MODELS.get(spec)
    B = sp.Matrix(model.der.input_matrix)
    if B.shape != (model.n, model.n) or B != sp.eye(model.n):
        raise InvalidInput(
            ["path", "system_id"],
            f"{spec.id}: identification needs one torque or force per joint (B = I)",
        )
    if not forms_of(model):
        raise InvalidInput(["path", "system_id"], f"{spec.id} has no symbolic regressor")
    return model


def relations(der, names: dict) -> list[str]:
    """The base set's merges as LaTeX: "m_2 ℓ_1² and I_1 multiply the same column of Y"."""
    base, full = der.base, der.regressor
    if base is None or full is None:
        return []
    out = []
    for b, th in enumerate(full.theta):
        if b in base.kept:
            continue
        combo = [(base.K[a, b], full.theta[base.kept[a]]) for a in range(len(base.kept))]
        combo = [(k, t) for k, t in combo if k != 0]
        tb = sp.latex(th, symbol_names=names)
        if len(combo) == 1 and combo[0][0] == 1:
            other = sp.latex(combo[0][1], symbol_names=names)
            out.append(rf"{tb}\ \text{{and}}\ {other}\ \text{{multiply the same column of }} Y")
        else:
            rhs = " + ".join(
                rf"{sp.latex(k)}\,y_{{{sp.latex(t, symbol_names=names)}}}" for k, t in combo
            )
            out.append(rf"y_{{{tb}}} = {rhs or '0'}")
    return out


_EXPERIMENTS: OrderedDict = OrderedDict()


_EXPERIMENTS_LOCK = threading.Lock()


def experiment(model, key, **kwargs) -> Experiment:
    """The same experiment is simulated once (moving the noise slider re-uses it)."""
    with _EXPERIMENTS_LOCK:
        hit = _EXPERIMENTS.get(key)
        if hit is not None:
            _EXPERIMENTS.move_to_end(key)
            return hit
    data = excite(model, **kwargs)
    with _EXPERIMENTS_LOCK:
        _EXPERIMENTS[key] = data
        while len(_EXPERIMENTS) > 16:
            _EXPERIMENTS.popitem(last=False)
    return data

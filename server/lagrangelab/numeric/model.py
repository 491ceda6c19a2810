"""The compiled model: numpy functions of a derivation, batched, with forward/inverse dynamics.

``compile(der)`` turns D(q), C(q, q̇), g(q), B(q), T, V, ∂L/∂q, the Christoffel symbols and
the regressor into generated code (CSE, see :mod:`.codegen`). Every function takes

* ``q``, ``qd``, ``qdd``, ``tau``: arrays of shape ``(..., n)`` (leading batch dimensions
  broadcast), in the coordinate order ``model.coordinate_names``;
* ``params``: ``None`` (defaults), a dict ``{name: value}`` (missing names take their
  defaults) or an array in the order ``model.parameter_names``.

Forward dynamics solves ``D q̈ = τ − C q̇ − g`` by Cholesky (D is SPD); a singular or
indefinite D raises :class:`SingularMassMatrix`.

>>> import numpy as np, lagrangelab as ll
>>> model = ll.compile(ll.derive(ll.load_system("planar_elbow"), cache=False))
>>> model.coordinate_names
('q1', 'q2')
>>> q, qd = np.array([0.3, -0.4]), np.array([0.5, 1.0])
>>> qdd = model.forward_dynamics(q, qd, np.array([1.0, 0.2]))
>>> bool(np.allclose(model.inverse_dynamics(q, qd, qdd), [1.0, 0.2]))
True
>>> model.mass_matrix(np.zeros((5, 2))).shape
(5, 2, 2)
"""

from __future__ import annotations

import logging
import os
import pickle
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from ..mechanics.cache import cache_dir
from .codegen import Kernel, build_kernel, kernel_from_source

log = logging.getLogger(__name__)

__all__ = ["CompiledModel", "SingularMassMatrix", "compile_model"]

CODEGEN_FORMAT = 1


class SingularMassMatrix(np.linalg.LinAlgError):
    """D(q) is singular or not positive definite at this state (e.g. a zero mass)."""


@dataclass
class CompiledModel:
    """Numeric functions of one derivation. Build with :func:`compile_model`."""

    der: object
    coordinate_names: tuple[str, ...]
    velocity_names: tuple[str, ...]
    parameter_names: tuple[str, ...]
    input_names: tuple[str, ...]
    defaults: np.ndarray
    _kernels: dict = field(default_factory=dict, repr=False)
    _sources: dict = field(default_factory=dict, repr=False)

    @property
    def n(self) -> int:
        return len(self.velocity_names)

    @property
    def nq(self) -> int:
        return len(self.coordinate_names)

    @property
    def system_id(self) -> str:
        return self.der.spec.id

    # --- parameters ----------------------------------------------------------------------
    def params_array(self, params=None) -> np.ndarray:
        """Parameters as an array in ``parameter_names`` order (defaults filled in)."""
        if params is None:
            return self.defaults
        if isinstance(params, Mapping):
            out = self.defaults.copy()
            index = {n: i for i, n in enumerate(self.parameter_names)}
            for k, v in params.items():
                if k not in index:
                    raise KeyError(f"unknown parameter {k!r}; known: {', '.join(index)}")
                out[index[k]] = float(v)
            return out
        arr = np.asarray(params, float)
        if arr.shape[-1] != len(self.parameter_names):
            raise ValueError(f"expected {len(self.parameter_names)} parameters, got {arr.shape}")
        return arr

    # --- kernels ---------------------------------------------------------------------------
    def _kernel(self, name: str) -> Kernel:
        k = self._kernels.get(name)
        if k is None:
            k = self._build(name)
            self._kernels[name] = k
        return k

    def _build(self, name: str) -> Kernel:
        der, spec = self.der, self.der.spec
        q, v, a = self._symbols()
        p = spec.params
        Q, QV, QVA = (
            (("q", q), ("p", p)),
            (("q", q), ("qd", v), ("p", p)),
            (("q", q), ("qd", v), ("qdd", a), ("p", p)),
        )
        vv = sp.Matrix(v)
        outputs: dict
        if name == "dynamics":
            bias = der.coriolis_matrix * vv + der.gravity
            outputs, args = {"D": der.mass_matrix, "h": bias}, QV
        elif name == "mass_matrix":
            outputs, args = {"D": der.mass_matrix}, Q
        elif name == "coriolis":
            outputs, args = {"C": der.coriolis_matrix}, QV
        elif name == "gravity":
            outputs, args = {"g": der.gravity}, Q
        elif name == "input_matrix":
            B = der.input_matrix
            outputs = {"B": B if B.cols else sp.zeros(B.rows, 1)}
            args = Q
        elif name == "energies":
            outputs, args = {"T": der.kinetic_energy, "V": der.potential_energy}, QV
        elif name == "dL_dq":
            outputs, args = {"dL_dq": der.dL_dq}, QV
        elif name == "christoffel":
            n = len(v)
            flat = sp.Matrix(n * n, n, lambda r, c: der.christoffel[r // n][r % n][c])
            outputs, args = {"c": flat}, Q
        elif name == "regressor":
            if der.regressor is None or not der.regressor.ok:
                raise NotImplementedError(f"{spec.id}: no symbolic regressor")
            outputs, args = {"Y": der.regressor.Y}, QVA
        elif name == "theta":
            if der.regressor is None or not der.regressor.ok:
                raise NotImplementedError(f"{spec.id}: no symbolic regressor")
            outputs = {"theta": sp.Matrix(der.regressor.theta)}
            args = (("p", p),)
        else:
            raise KeyError(name)
        src = self._sources.get(name)
        if src is not None:
            return kernel_from_source(name, *src)
        k = build_kernel(name, outputs, args)
        self._sources[name] = (k.arg_names, k.shapes, k.source, k.ops)
        _store_sources(self)
        return k

    def _symbols(self):
        spec = self.der.spec
        vel = getattr(self.der, "velocity_symbols", None)
        if vel:
            return spec.q, tuple(vel), tuple(sp.Symbol(f"{s.name}_dot") for s in vel)
        return spec.q, spec.q_dot, spec.q_ddot

    # --- the numeric API -------------------------------------------------------------------
    def mass_matrix(self, q, params=None) -> np.ndarray:
        """D(q), shape (..., n, n)."""
        return self._kernel("mass_matrix")(q, self.params_array(params))["D"]

    def coriolis_matrix(self, q, qd, params=None) -> np.ndarray:
        """C(q, q̇) built from Christoffel symbols (Spong 6.3.13), shape (..., n, n)."""
        return self._kernel("coriolis")(q, qd, self.params_array(params))["C"]

    def gravity(self, q, params=None) -> np.ndarray:
        """g(q) = ∂V/∂q, shape (..., n)."""
        return self._kernel("gravity")(q, self.params_array(params))["g"][..., 0]

    def bias(self, q, qd, params=None) -> np.ndarray:
        """C(q, q̇) q̇ + g(q), shape (..., n)."""
        return self._kernel("dynamics")(q, qd, self.params_array(params))["h"][..., 0]

    def input_matrix(self, q, params=None) -> np.ndarray:
        """B(q) with τ = B u, shape (..., n, m)."""
        B = self._kernel("input_matrix")(q, self.params_array(params))["B"]
        return B[..., : len(self.input_names)]

    def kinetic_energy(self, q, qd, params=None) -> np.ndarray:
        return self._kernel("energies")(q, qd, self.params_array(params))["T"]

    def potential_energy(self, q, params=None, qd=None) -> np.ndarray:
        qd = np.zeros((*np.shape(q)[:-1], self.n)) if qd is None else qd
        return self._kernel("energies")(q, qd, self.params_array(params))["V"]

    def energies(self, q, qd, params=None) -> tuple[np.ndarray, np.ndarray]:
        out = self._kernel("energies")(q, qd, self.params_array(params))
        return out["T"], out["V"]

    def dL_dq(self, q, qd, params=None) -> np.ndarray:
        """∂L/∂q at (q, q̇), shape (..., n) — the force term of the Hamiltonian form."""
        return self._kernel("dL_dq")(q, qd, self.params_array(params))["dL_dq"][..., 0]

    def christoffel(self, q, params=None) -> np.ndarray:
        """Spong's c_ijk, shape (..., n, n, n) indexed [i, j, k]."""
        n = self.n
        c = self._kernel("christoffel")(q, self.params_array(params))["c"]
        return c.reshape((*c.shape[:-2], n, n, n))

    def regressor(self, q, qd, qdd, params=None) -> np.ndarray:
        """Y(q, q̇, q̈), shape (..., n, p); ``Y @ theta(params) = τ``."""
        return self._kernel("regressor")(q, qd, qdd, self.params_array(params))["Y"]

    def theta(self, params=None) -> np.ndarray:
        return self._kernel("theta")(self.params_array(params))["theta"][..., 0]

    def power(self, q, qd, u, params=None) -> np.ndarray:
        """Input power P = (B u) · q̇."""
        tau = np.einsum("...ij,...j->...i", self.input_matrix(q, params), u)
        return np.einsum("...i,...i->...", tau, qd)

    def inverse_dynamics(self, q, qd, qdd, params=None) -> np.ndarray:
        """τ = D(q) q̈ + C(q, q̇) q̇ + g(q) (Spong 6.3.12), shape (..., n)."""
        out = self._kernel("dynamics")(q, qd, self.params_array(params))
        return np.einsum("...ij,...j->...i", out["D"], qdd) + out["h"][..., 0]

    def forward_dynamics(self, q, qd, tau, params=None) -> np.ndarray:
        """q̈ = D⁻¹(τ − C q̇ − g), by Cholesky; raises SingularMassMatrix if D is not SPD."""
        out = self._kernel("dynamics")(q, qd, self.params_array(params))
        rhs = np.asarray(tau, float) - out["h"][..., 0]
        return solve_spd(out["D"], rhs)


def solve_spd(D: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve D x = rhs for symmetric positive definite D (batched), by Cholesky."""
    try:
        L = np.linalg.cholesky(D)
    except np.linalg.LinAlgError as exc:
        raise SingularMassMatrix(
            "the inertia matrix D(q) is singular or not positive definite at this state "
            "(check that masses and inertias are positive)"
        ) from exc
    rhs = np.broadcast_to(rhs, D.shape[:-1])
    if D.ndim == 2 and D.shape[0] <= 3:
        y = _forward_sub(L, rhs)
        return _back_sub(L, y)
    y = np.linalg.solve(L, rhs[..., None])
    return np.linalg.solve(np.swapaxes(L, -1, -2), y)[..., 0]


def _forward_sub(L, b):
    n = len(b)
    y = np.empty(n)
    for i in range(n):
        y[i] = (b[i] - L[i, :i] @ y[:i]) / L[i, i]
    return y


def _back_sub(L, y):
    n = len(y)
    x = np.empty(n)
    for i in reversed(range(n)):
        x[i] = (y[i] - L[i + 1 :, i] @ x[i + 1 :]) / L[i, i]
    return x


# --- cache of generated sources ---------------------------------------------------------------
def _sources_path(der):
    spec = der.spec
    return cache_dir() / "compiled" / f"{spec.id}-{spec.fingerprint()}-c{CODEGEN_FORMAT}.pickle"


def _load_sources(der) -> dict:
    try:
        with _sources_path(der).open("rb") as fh:
            data = pickle.load(fh)
        return data if isinstance(data, dict) else {}
    except FileNotFoundError:
        return {}
    except Exception as exc:  # corrupt: rebuild
        log.warning("compiled-model cache does not load (%s); rebuilding", exc)
        return {}


def _store_sources(model: CompiledModel) -> None:
    path = _sources_path(model.der)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            pickle.dump(model._sources, fh, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
    except OSError as exc:
        log.warning("cannot write compiled-model cache: %s", exc)


_MODELS: dict = {}


def compile_model(der, *, cache: bool = True) -> CompiledModel:
    """Compile a derivation to numeric functions (kernels are generated on first use and
    cached on disk with the derivation, keyed by the spec's hash)."""
    spec = der.spec
    key = (spec.id, spec.fingerprint())
    if cache and key in _MODELS:
        return _MODELS[key]
    vel = getattr(der, "velocity_symbols", None)
    model = CompiledModel(
        der=der,
        coordinate_names=tuple(s.name for s in spec.q),
        velocity_names=tuple(s.name for s in (vel or spec.q_dot)),
        parameter_names=tuple(p.name for p in spec.parameters),
        input_names=tuple(i.name for i in spec.inputs),
        defaults=np.array([p.default for p in spec.parameters], float),
    )
    if cache:
        model._sources.update(_load_sources(der))
        _MODELS[key] = model
    return model

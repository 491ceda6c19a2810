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

import json
import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import sympy as sp

from ..mechanics import cache as disk_cache
from ..mechanics.results import Derivation
from ..mechanics.spec import TIME
from .codegen import Kernel, build_kernel, kernel_from_source

if TYPE_CHECKING:
    from .cgen import CDynamics

log = logging.getLogger(__name__)

Params = Mapping[str, float] | npt.ArrayLike | None
"""A model's parameters: ``None`` (the defaults), ``{name: value}`` or an array in
``parameter_names`` order (:meth:`CompiledModel.params_array`)."""

__all__ = ["CompiledModel", "SingularMassMatrix", "compile_model"]

_KernelSource = tuple[tuple[str, ...], dict[str, tuple[int, ...]], str, int]
"""A generated kernel as :func:`.codegen.kernel_from_source` takes it: argument names,
output shapes, source and operation count."""


class SingularMassMatrix(np.linalg.LinAlgError):
    """D(q) is singular or not positive definite at this state (e.g. a zero mass)."""


@dataclass
class CompiledModel:
    """Numeric functions of one derivation. Build with :func:`compile_model`."""

    der: Derivation
    coordinate_names: tuple[str, ...]
    velocity_names: tuple[str, ...]
    parameter_names: tuple[str, ...]
    input_names: tuple[str, ...]
    defaults: np.ndarray
    backend: str = "auto"
    """``auto`` (C where a compiler exists, else numpy), ``c`` or ``numpy``."""
    cache: bool = True
    """Read and write generated kernels in the disk cache (:mod:`..mechanics.cache`)."""
    _kernels: dict[str, Any] = field(default_factory=dict, repr=False)
    _sources: dict[str, _KernelSource] = field(default_factory=dict, repr=False)
    _dg_dq: Callable[..., Any] | None = field(default=None, repr=False)
    """∂g/∂q lambdified on first use (:meth:`gravity_jacobian`)."""
    _dh: Callable[..., Any] | None = field(default=None, repr=False)
    """∂h/∂q, ∂h/∂q̇ at rest, lambdified on first use (:meth:`bias_jacobians`)."""
    timed: bool = field(init=False, default=False)
    """Whether the system names the time t (a driven support): then every kernel and the
    C code take t as one more, last, parameter (:meth:`params_at`) and the methods take
    ``t=``; for other systems ``t`` is accepted and ignored."""

    def __post_init__(self) -> None:
        self.timed = self.der.spec.time_dependent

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
    def params_array(self, params: Params = None) -> np.ndarray:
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

    def params_at(self, params: Params = None, t: npt.ArrayLike = 0.0) -> np.ndarray:
        """What the kernels and the C code take as their parameters: :meth:`params_array`,
        and for a driven system (:attr:`timed`) the time t appended as the last entry
        (t and the parameters broadcast: one time per row of a batch)."""
        p = self.params_array(params)
        if not self.timed:
            return p
        if p.ndim == 1 and np.ndim(t) == 0:  # one state: the common case, kept cheap
            out = np.empty(len(p) + 1)
            out[:-1], out[-1] = p, t
            return out
        tt = np.asarray(t, float)
        shape = np.broadcast_shapes(p.shape[:-1], tt.shape)
        return np.concatenate(
            [np.broadcast_to(p, (*shape, p.shape[-1])), np.broadcast_to(tt, shape)[..., None]],
            axis=-1,
        )

    @property
    def kernel_parameters(self) -> tuple[sp.Symbol, ...]:
        """The symbols of :meth:`params_at`'s entries: the parameters, then t if timed."""
        params: tuple[sp.Symbol, ...] = self.der.spec.params
        return (*params, TIME) if self.timed else params

    # --- kernels ---------------------------------------------------------------------------
    def kernel(self, name: str) -> Kernel:
        """The compiled kernel ``name`` (``"dynamics"``, ``"energies"``, ``"input_matrix"``,
        ``"mass_matrix"``, ``"velocity_map"``...), built on first use and kept."""
        k = self._kernels.get(name)
        if k is None:
            k = self._build(name)
            self._kernels[name] = k
        return k

    def _build(self, name: str) -> Kernel:
        src = self._sources.get(name)  # generated for a sibling model (with_backend)
        if src is not None:
            return kernel_from_source(name, *src)
        if self.cache:
            spec = self.der.spec
            k = disk_cache.get_or_build(
                disk_cache.KERNELS,
                (spec.id, spec.fingerprint(), name),
                lambda: self._generate(name),
                serialize=_kernel_bytes,
                deserialize=lambda payload: _kernel_of(name, payload),
                label=spec.id,
            )
        else:
            k = self._generate(name)
        self._sources[name] = (k.arg_names, k.shapes, k.source, k.ops)
        return k

    def _generate(self, name: str) -> Kernel:
        """Generate kernel ``name`` from the derivation (CSE and code, :mod:`.codegen`)."""
        der, spec = self.der, self.der.spec
        q, v, a = self._symbols()
        p = self.kernel_parameters
        Q, QV, QVA = (
            (("q", q), ("p", p)),
            (("q", q), ("qd", v), ("p", p)),
            (("q", q), ("qd", v), ("qdd", a), ("p", p)),
        )
        vv = sp.Matrix(v)
        outputs: dict[str, sp.MatrixBase | sp.Expr]
        args: tuple[tuple[str, Any], ...]  # (argument name, its symbols) in call order
        if name == "dynamics":
            outputs, args = {"D": der.mass_matrix, "h": der.bias}, QV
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
        elif name == "energies":  # the ledger's: T + V, or the Jacobi integral T₂ + (V − T₀)
            T, V = der.ledger_energies
            outputs, args = {"T": T, "V": V}, QV
        elif name == "dissipation":
            power = (vv.T * der.damping)[0] if der.damping is not None else sp.Integer(0)
            outputs, args = {"P": sp.Matrix([power])}, QV
        elif name == "drive":  # −∂L/∂t, the drive's power on the Jacobi integral
            power = der.drive_power if der.drive_power is not None else sp.Integer(0)
            outputs, args = {"P": sp.Matrix([power])}, QV
        elif name == "velocity_map":
            outputs, args = {"J": der.body_form["velocity_map"]}, Q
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
        return build_kernel(name, outputs, args)

    def _symbols(
        self,
    ) -> tuple[tuple[sp.Symbol, ...], tuple[sp.Symbol, ...], tuple[sp.Symbol, ...]]:
        # the free body's velocities are its twist ξ, not q̇: the derivation says which
        return self.der.q, self.der.q_dot, self.der.q_ddot

    # --- the numeric API -------------------------------------------------------------------
    @property
    def has_pose_map(self) -> bool:
        """Whether q̇ ≠ velocity (the free body: q̇ = J(q) ξ with a unit quaternion in q)."""
        return "velocity_map" in getattr(self.der, "body_form", {})

    def position_rate(
        self, q: npt.ArrayLike, v: npt.ArrayLike, params: Params = None, *, t: npt.ArrayLike = 0.0
    ) -> np.ndarray:
        """q̇ = J(q) v (the identity for ordinary coordinates)."""
        if not self.has_pose_map:
            return np.asarray(v, float)
        J = self.kernel("velocity_map")(q, self.params_at(params, t))["J"]
        vel = np.asarray(v, float)
        rate: np.ndarray = J @ vel if J.ndim == 2 else np.einsum("...ij,...j->...i", J, vel)
        return rate

    def normalize(self, q: np.ndarray) -> np.ndarray:
        """Project q back on its manifold: renormalise the free body's quaternion."""
        if not self.has_pose_map:
            return q
        out = np.array(q, float)
        quat = out[..., 3:7]
        out[..., 3:7] = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
        return out

    def mass_matrix(
        self, q: npt.ArrayLike, params: Params = None, *, t: npt.ArrayLike = 0.0
    ) -> np.ndarray:
        """D(q), shape (..., n, n)."""
        return self.kernel("mass_matrix")(q, self.params_at(params, t))["D"]

    def coriolis_matrix(
        self, q: npt.ArrayLike, qd: npt.ArrayLike, params: Params = None, *, t: npt.ArrayLike = 0.0
    ) -> np.ndarray:
        """C(q, q̇) built from Christoffel symbols (Spong 6.3.13), shape (..., n, n)."""
        return self.kernel("coriolis")(q, qd, self.params_at(params, t))["C"]

    def gravity(
        self, q: npt.ArrayLike, params: Params = None, *, t: npt.ArrayLike = 0.0
    ) -> np.ndarray:
        """g(q) = ∂V/∂q, shape (..., n)."""
        return self.kernel("gravity")(q, self.params_at(params, t))["g"][..., 0]

    def bias(
        self, q: npt.ArrayLike, qd: npt.ArrayLike, params: Params = None, *, t: npt.ArrayLike = 0.0
    ) -> np.ndarray:
        """C(q, q̇) q̇ + g(q), shape (..., n)."""
        return self.kernel("dynamics")(q, qd, self.params_at(params, t))["h"][..., 0]

    @property
    def constant_input_matrix(self) -> bool:
        """B depends neither on q nor on t (joint torques, the cart-pole's [1, 0]ᵀ)."""
        return not (self.der.input_matrix.free_symbols & {*self.der.q, TIME})

    def gravity_jacobian(
        self, q: npt.ArrayLike, params: Params = None, *, t: npt.ArrayLike = 0.0
    ) -> np.ndarray:
        """∂g/∂q at one configuration, shape (n, nq): the stiffness of gravity about an
        equilibrium, for linearizing ẋ = A x + B u there (:func:`..numeric.inputs.linearize`).

        Rarely needed (one LQR design), so taken from the symbolic jacobian by ``lambdify``
        on first use rather than generated as a kernel.
        """
        if self._dg_dq is None:
            spec = self.der.spec
            self._dg_dq = sp.lambdify(
                (spec.q, self.kernel_parameters), self.der.gravity.jacobian(spec.q), "numpy"
            )
        p = self.params_at(params, t)
        return np.asarray(self._dg_dq(list(np.asarray(q, float)), list(p)), float)

    def bias_jacobians(
        self, q: npt.ArrayLike, params: Params = None, *, t: npt.ArrayLike = 0.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(∂h/∂q, ∂h/∂q̇)`` at ``(q, q̇ = 0)`` of the whole bias ``h`` (:attr:`~.Derivation.bias`:
        ``C q̇ + g`` and the gyroscopic, rate-free and damping terms), each (n, n): the
        linearization of a system beyond the natural form, where the damping and G q̇
        are first order in q̇ and −∂T₀/∂q adds to the stiffness. Lambdified on first use."""
        if self._dh is None:
            spec, der = self.der.spec, self.der
            at_rest = {v: 0 for v in der.q_dot}
            h = der.bias
            jac = (h.jacobian(spec.q).xreplace(at_rest), h.jacobian(der.q_dot).xreplace(at_rest))
            self._dh = sp.lambdify((spec.q, self.kernel_parameters), jac, "numpy")
        p = self.params_at(params, t)
        dq, dv = self._dh(list(np.asarray(q, float)), list(p))
        return np.asarray(dq, float), np.asarray(dv, float)

    def input_matrix(
        self, q: npt.ArrayLike, params: Params = None, *, t: npt.ArrayLike = 0.0
    ) -> np.ndarray:
        """B(q) with τ = B u, shape (..., n, m)."""
        B = self.kernel("input_matrix")(q, self.params_at(params, t))["B"]
        return B[..., : len(self.input_names)]

    def kinetic_energy(
        self, q: npt.ArrayLike, qd: npt.ArrayLike, params: Params = None, *, t: npt.ArrayLike = 0.0
    ) -> np.ndarray:
        return self.kernel("energies")(q, qd, self.params_at(params, t))["T"]

    def potential_energy(
        self,
        q: npt.ArrayLike,
        params: Params = None,
        qd: npt.ArrayLike | None = None,
        *,
        t: npt.ArrayLike = 0.0,
    ) -> np.ndarray:
        qd = np.zeros((*np.shape(q)[:-1], self.n)) if qd is None else qd
        return self.kernel("energies")(q, qd, self.params_at(params, t))["V"]

    def energies(
        self, q: npt.ArrayLike, qd: npt.ArrayLike, params: Params = None, *, t: npt.ArrayLike = 0.0
    ) -> tuple[np.ndarray, np.ndarray]:
        out = self.kernel("energies")(q, qd, self.params_at(params, t))
        return out["T"], out["V"]

    @property
    def natural_form(self) -> bool:
        """T = ½ q̇ᵀ D q̇, no damper and no explicit time: what the midpoint rule's
        Hamiltonian form ``p = D q̇, ṗ = ∂L/∂q + τ`` (and its work ledger) assumes."""
        der = self.der
        natural = getattr(der, "kinetic_parts", None) is None and not self.dissipates
        return natural and not self.timed

    MIDPOINT_REFUSAL = (
        "the midpoint integrator's Hamiltonian form needs T = ½ q̇ᵀ D(q) q̇, no "
        "dissipation and no explicit time; use rk4 or rk45 for this system"
    )

    @property
    def dissipates(self) -> bool:
        """Whether the system has a Rayleigh dissipation function (a damper)."""
        return getattr(self.der, "damping", None) is not None

    def dissipated_power(
        self, q: npt.ArrayLike, qd: npt.ArrayLike, params: Params = None, *, t: npt.ArrayLike = 0.0
    ) -> np.ndarray:
        """``q̇ᵀ ∂R/∂q̇ ≥ 0``, the power the dampers take out of the energy, shape (...)."""
        if not self.dissipates:
            return np.zeros(np.shape(qd)[:-1])
        return self.kernel("dissipation")(q, qd, self.params_at(params, t))["P"][..., 0, 0]

    def drive_power(
        self, q: npt.ArrayLike, qd: npt.ArrayLike, params: Params = None, *, t: npt.ArrayLike = 0.0
    ) -> np.ndarray:
        """``−∂L/∂t`` at (q, q̇, t), shape (...): the power the drive of a driven system
        puts into the Jacobi integral h = T₂ − T₀ + V (zero where nothing names t).
        With it the ledger balances ``h(t) − h(0) = ∫ (τᵀq̇ − q̇ᵀ∂R/∂q̇ − ∂L/∂t) dt``."""
        if not self.timed:
            return np.zeros(np.shape(qd)[:-1])
        return self.kernel("drive")(q, qd, self.params_at(params, t))["P"][..., 0, 0]

    def dL_dq(
        self, q: npt.ArrayLike, qd: npt.ArrayLike, params: Params = None, *, t: npt.ArrayLike = 0.0
    ) -> np.ndarray:
        """∂L/∂q at (q, q̇), shape (..., n) — the force term of the Hamiltonian form."""
        return self.kernel("dL_dq")(q, qd, self.params_at(params, t))["dL_dq"][..., 0]

    def christoffel(
        self, q: npt.ArrayLike, params: Params = None, *, t: npt.ArrayLike = 0.0
    ) -> np.ndarray:
        """Spong's c_ijk, shape (..., n, n, n) indexed [i, j, k]."""
        n = self.n
        c = self.kernel("christoffel")(q, self.params_at(params, t))["c"]
        return c.reshape((*c.shape[:-2], n, n, n))

    def regressor(
        self,
        q: npt.ArrayLike,
        qd: npt.ArrayLike,
        qdd: npt.ArrayLike,
        params: Params = None,
        *,
        t: npt.ArrayLike = 0.0,
    ) -> np.ndarray:
        """Y(q, q̇, q̈), shape (..., n, p); ``Y @ theta(params) = τ``."""
        return self.kernel("regressor")(q, qd, qdd, self.params_at(params, t))["Y"]

    def theta(self, params: Params = None, *, t: npt.ArrayLike = 0.0) -> np.ndarray:
        return self.kernel("theta")(self.params_at(params, t))["theta"][..., 0]

    def power(
        self,
        q: npt.ArrayLike,
        qd: npt.ArrayLike,
        u: npt.ArrayLike,
        params: Params = None,
        *,
        t: npt.ArrayLike = 0.0,
    ) -> np.ndarray:
        """Input power P = (B u) · q̇."""
        B = self.input_matrix(q, params, t=t)
        tau = np.einsum("...ij,...j->...i", B, np.asarray(u, float))
        power: np.ndarray = np.einsum("...i,...i->...", tau, np.asarray(qd, float))
        return power

    def inverse_dynamics(
        self,
        q: npt.ArrayLike,
        qd: npt.ArrayLike,
        qdd: npt.ArrayLike,
        params: Params = None,
        *,
        t: npt.ArrayLike = 0.0,
    ) -> np.ndarray:
        """τ = D(q) q̈ + C(q, q̇) q̇ + g(q) (Spong 6.3.12), shape (..., n)."""
        c = self.c
        if c is not None:
            return c.inverse_dynamics(q, qd, qdd, self.params_at(params, t))
        out = self.kernel("dynamics")(q, qd, self.params_at(params, t))
        D_qdd = np.einsum("...ij,...j->...i", out["D"], np.asarray(qdd, float))
        tau: np.ndarray = D_qdd + out["h"][..., 0]
        return tau

    @property
    def c(self) -> CDynamics | None:
        """The compiled C forward dynamics (:mod:`.cgen`), or ``None`` (no compiler, or
        ``backend="numpy"``). Built on first use, cached on disk."""
        if "_c" not in self._kernels:
            c = None
            if self.backend in ("auto", "c"):
                from .cgen import build_c_dynamics

                q, v, _ = self._symbols()
                c = build_c_dynamics(self.der, q, v, self.kernel_parameters, cache=self.cache)
                if c is None and self.backend == "c":
                    raise RuntimeError("backend 'c' requested but no C compiler is available")
            self._kernels["_c"] = c
        c_dynamics: CDynamics | None = self._kernels["_c"]
        return c_dynamics

    def forward_dynamics(
        self,
        q: npt.ArrayLike,
        qd: npt.ArrayLike,
        tau: npt.ArrayLike,
        params: Params = None,
        *,
        t: npt.ArrayLike = 0.0,
    ) -> np.ndarray:
        """q̈ = D⁻¹(τ − C q̇ − g), by Cholesky; raises SingularMassMatrix if D is not SPD."""
        # (the hot path of every simulation: no extra call where nothing names t)
        p = self.params_at(params, t) if self.timed else self.params_array(params)
        c = self.c
        if c is not None:
            qdd = c.forward_dynamics(q, qd, tau, p)
            if qdd is None:
                raise SingularMassMatrix(
                    "the inertia matrix D(q) is singular or not positive definite at this "
                    "state (check that masses and inertias are positive)"
                )
            return qdd
        out = self.kernel("dynamics")(q, qd, p)
        rhs = np.asarray(tau, float) - out["h"][..., 0]
        return solve_spd(out["D"], rhs)

    def with_backend(self, backend: str) -> CompiledModel:
        """The same model evaluated with another backend (shares the generated kernels)."""
        other = CompiledModel(
            self.der,
            self.coordinate_names,
            self.velocity_names,
            self.parameter_names,
            self.input_names,
            self.defaults,
            backend,
            self.cache,
        )
        other._sources = self._sources
        other._kernels = {k: v for k, v in self._kernels.items() if k != "_c"}
        return other


def solve_spd(D: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve D x = rhs for symmetric positive definite D (batched), by Cholesky."""
    try:
        L = np.linalg.cholesky(D)
    except np.linalg.LinAlgError as exc:
        raise SingularMassMatrix(
            "the inertia matrix D(q) is singular or not positive definite at this state "
            "(check that masses and inertias are positive)"
        ) from exc
    if D.ndim == 2:
        return _cholesky_solve(L.tolist(), np.broadcast_to(rhs, D.shape[:-1]).tolist())
    rhs = np.broadcast_to(rhs, D.shape[:-1])
    y = np.linalg.solve(L, rhs[..., None])
    return np.linalg.solve(np.swapaxes(L, -1, -2), y)[..., 0]


def _cholesky_solve(L: list[list[float]], b: list[float]) -> np.ndarray:
    """L Lᵀ x = b by forward and back substitution on Python floats (one small system:
    cheaper than two numpy solves)."""
    n = len(b)
    y = [0.0] * n
    for i in range(n):
        row = L[i]
        y[i] = (b[i] - sum(row[j] * y[j] for j in range(i))) / row[i]
    x = [0.0] * n
    for i in reversed(range(n)):
        x[i] = (y[i] - sum(L[j][i] * x[j] for j in range(i + 1, n))) / L[i][i]
    return np.array(x)


# --- generated kernels in the disk cache -----------------------------------------------------
def _kernel_bytes(k: Kernel) -> bytes:
    """A kernel as JSON: its source and argument order (no pickle: it is exec'd anyway,
    but only after :mod:`..mechanics.cache` authenticated it)."""
    shapes = {out: list(shape) for out, shape in k.shapes.items()}
    return json.dumps(
        {"arg_names": list(k.arg_names), "shapes": shapes, "source": k.source, "ops": k.ops}
    ).encode()


def _kernel_of(name: str, payload: bytes) -> Kernel:
    d = json.loads(payload)
    shapes = {out: tuple(shape) for out, shape in d["shapes"].items()}
    return kernel_from_source(name, tuple(d["arg_names"]), shapes, d["source"], int(d["ops"]))


_MODELS: dict[tuple[str, str, str], CompiledModel] = {}


def compile_model(der: Derivation, *, cache: bool = True, backend: str = "auto") -> CompiledModel:
    """Compile a derivation to numeric functions (kernels are generated on first use and
    cached on disk, keyed by the spec's hash and the engine's code; ``cache=False``
    neither reads nor writes them)."""
    if backend not in ("auto", "c", "numpy"):
        raise ValueError(f"unknown backend {backend!r}; allowed: auto, c, numpy")
    spec = der.spec
    key = (spec.id, spec.fingerprint(), backend)
    if cache and key in _MODELS:
        return _MODELS[key]
    model = CompiledModel(
        der=der,
        coordinate_names=tuple(s.name for s in spec.q),
        velocity_names=tuple(s.name for s in der.q_dot),
        parameter_names=tuple(p.name for p in spec.parameters),
        input_names=tuple(i.name for i in spec.inputs),
        defaults=np.array([p.default for p in spec.parameters], float),
        backend=backend,
        cache=cache,
    )
    if cache:
        _MODELS[key] = model
    return model

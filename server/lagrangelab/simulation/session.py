"""One live simulation: a system, its parameters and input, its state, play/pause, speed.

Physics runs at a fixed step ``h`` (1 ms by default) however often the display asks: each
display frame :meth:`Session.advance` integrates ``speed × (wall time since the last
frame)`` in whole steps and carries the remainder, so simulated time keeps pace with the
wall clock. RK4 with a constant input u runs the whole frame inside the compiled C code
(:mod:`lagrangelab.numeric.cgen`), which evaluates τ = B(q) u at every stage; inputs that
change in time or with the state are sampled once per physics step (u held over the step,
a zero-order hold, as a digital controller applies them; B(q) still follows q).

Parameter changes take effect at the next step of the running motion (the state is kept;
the energy changes with them); a new ``q0``/``q̇0`` or ``reset`` restarts from that state.
A blow-up — a non-finite state, a singular D(q), or the energy growing by more than 10 %
with no input — pauses the session, keeps the last good state and sets ``warning``.

The inputs' power ``P = τᵀ q̇`` (τ = B(q) u; for the free body the wrench on the body
twist) and their work ``W = ∫ P dt`` since the last restart are part of the state, so
that the energy balance ``E(t) − E(0) = W(t)`` can be watched. W is accumulated with
the integration itself, not sampled at the display rate: the Runge–Kutta paths (the C
one and the Python ones) carry W as one more state of the same integrator; the implicit
midpoint rule adds ``τ(z_½)ᵀ Δq``. The residual ``E(t) − E(0) − W(t)`` is then the
integrator's own energy error.

A driven system (one whose spec names the time t: a pivot moved as ``A cos(W t)``) runs on
the session's clock :attr:`t`: every Runge–Kutta stage is evaluated at its own time (the C
code reads t as the last parameter, :meth:`~..numeric.model.CompiledModel.params_at`), a
reset starts again at t = 0, and :attr:`work` adds the drive's ``∫ −∂L/∂t dt``, which moves
the Jacobi integral the energies are; :meth:`scene_params` hands the time to the 3D view.

>>> import lagrangelab as ll
>>> model = ll.compile(ll.derive(ll.load_system("inverted_pendulum")))
>>> s = Session("demo", model, q0=[0.1], qd0=[0.0])
>>> for _ in range(30):             # 30 display frames of 1/60 s at speed 1
...     moved = s.advance(1 / 60)
>>> round(s.t, 3), bool(s.q[0] > 0.1)  # half a second later it has fallen further
(0.5, True)
"""

from __future__ import annotations

import contextlib
import logging
import math
import threading
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..numeric.inputs import make_input
from ..numeric.integrators import dopri45, midpoint_step, rk4_step
from ..numeric.model import CompiledModel, SingularMassMatrix
from .derivation_check import checks_derivation, euler_lagrange_residual
from .playback import Playback

log = logging.getLogger(__name__)

__all__ = ["INTEGRATORS", "MAX_SPEED", "MIN_SPEED", "Session", "SessionError", "Trace"]

INTEGRATORS = ("rk4", "midpoint", "rk45")
MIN_SPEED, MAX_SPEED = 0.01, 10.0
MAX_FRAME = 0.1
"""Longest wall-clock gap one frame integrates (s): after a stall the motion slows down
instead of computing seconds of physics in one go."""
TRACE_SECONDS = 2.0
EL_EVERY = 6
"""Frames between two evaluations of the Euler–Lagrange residual (10 Hz at 60 Hz: a
number to read and a plot's points, not worth D, C and g at every frame)."""


class Trace:
    """The last ``n`` positions of a point (a ring buffer): appending writes one row, and
    the path comes out in order with :meth:`points` or as line segments."""

    def __init__(self, n: int):
        self._xyz = np.zeros((n, 3))
        self._next = 0
        self._len = 0

    def __len__(self) -> int:
        return self._len

    def append(self, xyz) -> None:
        self._xyz[self._next] = xyz
        self._next = (self._next + 1) % len(self._xyz)
        self._len = min(self._len + 1, len(self._xyz))

    def clear(self) -> None:
        self._next = self._len = 0

    def points(self) -> np.ndarray:
        """The positions, oldest first, shape (len, 3)."""
        if self._len < len(self._xyz):
            return self._xyz[: self._len].copy()
        return np.concatenate((self._xyz[self._next :], self._xyz[: self._next]))

    def segments(self) -> np.ndarray:
        """The path as float32 line segments (len − 1, 2, 3), as viser draws them."""
        pts = self.points()
        return np.stack((pts[:-1], pts[1:]), axis=1).astype(np.float32)


class SessionError(ValueError):
    """A setting is not allowed; ``field`` names it (the API answers 422)."""

    def __init__(self, field: str, message: str):
        super().__init__(message)
        self.field = field


def _finite(x: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(x)))


def _finite_state(q: np.ndarray, v: np.ndarray) -> bool:
    """q and q̇ finite (and their sum below 1e308, far beyond any motion worth showing).
    Plain Python floats — a sum with an inf or nan in it is not finite, and float
    addition never raises — since this runs for every session and frame, and numpy's
    array tests and error-state switches cost more than the few numbers themselves."""
    return math.isfinite(sum(q.tolist()) + sum(v.tolist()))


class Session:
    """State and settings of one live simulation (see the module doc).

    Every public method takes the session's lock, so the API thread, the viewer's drag
    callbacks and the ticker thread can call them concurrently.
    """

    def __init__(
        self,
        session_id: str,
        model: CompiledModel,
        *,
        params: Mapping[str, float] | None = None,
        q0=None,
        qd0=None,
        integrator: str = "rk4",
        input: Mapping | None = None,
        physics_dt: float = 1e-3,
        running: bool = True,
        speed: float = 1.0,
    ):
        if integrator not in INTEGRATORS:
            raise SessionError("integrator", f"integrator must be one of {', '.join(INTEGRATORS)}")
        if model.has_pose_map and integrator == "midpoint":
            raise SessionError(
                "integrator", "the free body is integrated on SO(3): use rk4 or rk45"
            )
        if integrator == "midpoint" and not model.natural_form:
            raise SessionError("integrator", model.MIDPOINT_REFUSAL)
        self.id = session_id
        self.model = model
        self.spec = model.der.spec
        self.system_id = self.spec.id
        self.integrator = integrator
        self.h = float(physics_dt)
        self.lock = threading.RLock()
        self.params: dict[str, float] = dict(self.spec.defaults())
        self.params.update(params or {})
        self.p = model.params_array(self.params)
        self.input_config: dict | None = dict(input) if input else None
        self._input = make_input(model, self.input_config, self.p)
        if q0 is None and self.spec.initial_q is not None:
            q0 = list(self.spec.initial_q)  # the system's own starting state (YAML initial:)
        if q0 is None:
            q0 = np.zeros(model.nq)
            if model.has_pose_map:
                q0[3] = 1.0  # the identity quaternion
        self.q0 = model.normalize(np.array(q0, float))
        self.qd0 = np.zeros(model.n) if qd0 is None else np.array(qd0, float)
        self.q, self.v, self.t = self.q0.copy(), self.qd0.copy(), 0.0
        self.running = running
        self.speed = float(speed)
        self.warning: str | None = None
        self.u = np.zeros(len(model.input_names))
        self.power = 0.0
        """Input power τᵀ q̇ at the current state (W)."""
        self.work = 0.0
        """Work of the inputs since the last restart, ∫ τᵀ q̇ dt (J), less the dampers'
        and, for a driven system, plus the drive's ∫ −∂L/∂t dt."""
        self.kinetic_energy = math.nan
        self.potential_energy = math.nan
        self._E0: float | None = None  # energy reference of the blow-up check
        self._W0 = 0.0  # the work done when _E0 was taken
        self._energy_frame = -1  # the frame T and V were computed at
        self._debt = 0.0  # simulated time owed to the wall clock, < h
        self.frame = 0
        """Counts changes of the state or settings; a viewer re-draws when it moves."""
        self.geometry_version = 0
        """Counts parameter changes; a viewer re-sizes its shapes when it moves."""
        n_trace = max(2, int(TRACE_SECONDS * 60))
        self.trace = Trace(n_trace)
        """The path of the scene's trace point (written by the viewer hub)."""
        self.created = time.monotonic()
        self.last_active = self.created
        self.viewers = 0
        self.streams = 0
        self.scene_updates = 0
        """Frames sent to this session's viewers (for tests and the benchmark)."""
        self._drag_running: bool | None = None
        self._checks = checks_derivation(model)
        self._frame_from: tuple | None = None  # (frame, q, v, t) before the last frame's steps
        self._el: tuple[int, float, float] | None = None  # (frame, residual, scale)
        self.playback: Playback | None = None
        """Two computed motions the view shows instead of this one (:mod:`.playback`)."""
        self._playback_running = False  # whether the live motion resumes after it
        self.watchers: list[tuple[Any, Any]] = []
        """``(event_loop, fn)`` pairs, the API's state streams: after a frame that changed
        the state, the ticker has ``fn(snapshot)`` run on ``event_loop``, and
        ``fn(None)`` when the session ends."""
        self.notified_frame = -1
        self._planned: tuple | None = None  # (frame, q, v, t) of a batched step under way
        self._no_input = np.zeros(len(model.input_names))
        self._no_force = np.zeros(model.n)
        self._B_const = model.input_matrix(self.q, self.p) if model.constant_input_matrix else None
        self._c = model.c if integrator == "rk4" and not model.has_pose_map else None
        self.u = self._input_now()
        self.power = self._power_now()
        self.update_energies()

    # --- settings ---------------------------------------------------------------------------
    def configure(
        self,
        *,
        params: Mapping[str, float] | None = None,
        input: Mapping | bool | None = False,
        q0=None,
        qd0=None,
        running: bool | None = None,
        reset: bool = False,
        speed: float | None = None,
    ) -> None:
        """Apply a PATCH: values are already validated against the spec's ranges.

        ``input=False`` leaves the input alone, ``None`` or ``{}`` removes it. A bad input
        description raises :class:`~lagrangelab.numeric.inputs.InputError` before
        anything changes.
        """
        with self.lock:
            new_params = dict(self.params)
            new_params.update(params or {})
            p = self.model.params_array(new_params)
            cfg = self.input_config if input is False else (dict(input) if input else None)
            # controllers depend on the parameters (gravity compensation, LQR): rebuild
            ctrl = make_input(self.model, cfg, p) if (params or input is not False) else None
            if speed is not None:
                if not MIN_SPEED <= speed <= MAX_SPEED:
                    raise SessionError("speed", f"speed must be in [{MIN_SPEED}, {MAX_SPEED}]")
                self.speed = float(speed)
            if params:
                self.params, self.p = new_params, p
                self._E0 = None  # the energy jumps with the parameters: new reference
                if self.model.constant_input_matrix:
                    self._B_const = self.model.input_matrix(self.q, self.p)
                self.geometry_version += 1
            if ctrl is not None:
                self.input_config, self._input = cfg, ctrl
                self._E0 = None
            restart = reset or q0 is not None or qd0 is not None
            if q0 is not None:
                self.q0 = self.model.normalize(np.array(q0, float))
            if qd0 is not None:
                self.qd0 = np.array(qd0, float)
            if restart:
                self.q, self.v, self.t = self.q0.copy(), self.qd0.copy(), 0.0
                self._debt, self._E0 = 0.0, None
                self.work = 0.0
                self.warning = None
                self.trace.clear()
            if running is not None:
                if running and not self.running:
                    self.warning = None
                self.running = bool(running)
            self.u = self._input_now()
            self.power = self._power_now()
            self.frame += 1
            self.update_energies()
            self.touch()

    def resume(self, q, qd, t: float) -> None:
        """Carry on from the state ``(q, qd)`` at time ``t`` instead of the initial state,
        which stays the one a reset returns to: how a page rebuilds a session the server
        lost (a restart, a worker that died), from the last state it was sent. The
        energy reference and the work start again here; the trace starts empty."""
        with self.lock:
            q = self.model.normalize(np.array(q, float))
            v = np.array(qd, float)
            if not _finite_state(q, v) or not math.isfinite(t) or t < 0:
                raise SessionError("resume", "the state to resume from must be finite, t ≥ 0")
            self.q, self.v, self.t = q, v, float(t)
            self._debt, self._E0 = 0.0, None
            self.work = 0.0
            self.trace.clear()
            self.u = self._input_now()
            self.power = self._power_now()
            self.frame += 1
            self.update_energies()

    def touch(self) -> None:
        """Mark the session as in use (it does not expire while touched)."""
        self.last_active = time.monotonic()

    # --- who watches it (the viewer hub, the API's state streams) ----------------------------
    def viewer_joined(self) -> None:
        """A 3D view attached: counted, the session in use, and its frame drawn at the
        next tick even when paused."""
        with self.lock:
            self.viewers += 1
            self.touch()
            self.frame += 1

    def viewer_left(self, *, all_of_them: bool = False) -> None:
        """A 3D view (or, the session ending, every one) went away."""
        with self.lock:
            self.viewers = 0 if all_of_them else max(0, self.viewers - 1)
            self.touch()

    def stream_opened(self, watcher: tuple[Any, Any]) -> None:
        """A state stream of the API started watching (``watcher``: see ``watchers``)."""
        self.watchers.append(watcher)
        with self.lock:
            self.streams += 1
            self.touch()

    def stream_closed(self, watcher: tuple[Any, Any]) -> None:
        with contextlib.suppress(ValueError):
            self.watchers.remove(watcher)
        with self.lock:
            self.streams = max(0, self.streams - 1)
            self.touch()

    def frame_shown(self, trace_point: Sequence[float] | None) -> None:
        """The hub sent a frame to this session's viewers; ``trace_point`` extends the
        trace (None: nothing to add, e.g. while a playback is shown)."""
        with self.lock:
            if trace_point is not None:
                self.trace.append(trace_point)
            self.scene_updates += 1

    # --- dragging (the viewer) ---------------------------------------------------------------
    def begin_drag(self) -> None:
        with self.lock:
            if self._drag_running is None:
                self._drag_running = self.running
            self.running = False

    def drag_to(self, q) -> None:
        """Show the pose q at rest (while a body is dragged)."""
        with self.lock:
            q = self.model.normalize(np.array(q, float))
            if not _finite(q):
                return
            self.q, self.v = q, np.zeros(self.model.n)
            self.power = 0.0
            self.frame += 1
            self.update_energies()

    def end_drag(self) -> None:
        """The dragged pose becomes the initial state (at rest); restart from it."""
        with self.lock:
            was_running = bool(self._drag_running)
            self._drag_running = None
            self.q0, self.qd0 = self.q.copy(), np.zeros(self.model.n)
            self.configure(reset=True, running=was_running)

    # --- playback of two computed motions (the view's ghost) --------------------------------
    def start_playback(self, playback: Playback) -> None:
        """Show ``playback`` in the view instead of the live motion, which pauses (one
        playback per session: a new one replaces the old)."""
        with self.lock:
            if self.playback is None:
                self._playback_running = self.running
            self.running = False
            self.playback = playback
            self.frame += 1
            self.touch()

    def seek_playback(self, time: float | None, playing: bool | None) -> Playback | None:
        """Move the playback to ``time`` and/or play or pause it (None: no playback)."""
        with self.lock:
            pb = self.playback
            if pb is not None:
                pb.seek(pb.time if time is None else time, playing=playing)
                self.frame += 1
                self.touch()
            return pb

    def end_playback(self) -> bool:
        """Back to the live motion, running again if it was; False if there was none."""
        with self.lock:
            if self.playback is None:
                return False
            self.playback = None
            self.running = self._playback_running
            self.frame += 1
            self.touch()
            return True

    def _advance_playback(self, wall_dt: float) -> None:
        """A display frame of the playback: its time moves with the wall clock, at speed 1
        as the overlay's own clock does (the live state stays where it paused)."""
        pb = self.playback
        if pb is not None and pb.advance(min(max(wall_dt, 0.0), MAX_FRAME)):
            self.frame += 1

    # --- stepping ---------------------------------------------------------------------------
    def _input_now(self) -> np.ndarray:
        if not self.model.input_names:
            return np.zeros(0)
        if self._input.kind == "none":
            return self._no_input
        try:
            return np.asarray(self._input(self.t, self.q, self.v), float)
        except Exception:  # a controller that fails at a strange state shows no arrow
            return np.zeros(len(self.model.input_names))

    def _u(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The physical inputs u at (t, q, q̇) (zeros without an input)."""
        if not self.model.input_names or self._input.kind == "none":
            return self._no_input
        return np.asarray(self._input(t, q, v), float)

    def _tau(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        if not self.model.input_names or self._input.kind == "none":
            return self._no_force
        u = self._input(t, q, v)
        if self._B_const is not None:
            return self._B_const @ u
        return self.model.input_matrix(q, self.p, t=t) @ u

    def _power_now(self) -> float:
        """P = τᵀ q̇ with τ = B(q) u at the current state (u as applied, see :attr:`u`)."""
        if not self.model.input_names or self._input.kind == "none" or not self.u.any():
            return 0.0
        try:
            B = (
                self._B_const
                if self._B_const is not None
                else self.model.input_matrix(self.q, self.p, t=self.t)
            )
            return float((B @ self.u) @ self.v)
        except Exception:  # as _input_now: a strange state shows no power
            return 0.0

    def _rhs_work(self, t: float, x: np.ndarray) -> np.ndarray:
        """d/dt of (q, q̇, W): the equations of motion at the time t and the power τᵀ q̇ of
        the inputs, less the power q̇ᵀ ∂R/∂q̇ that dampers dissipate, plus the drive's
        −∂L/∂t where the system names the time."""
        m, nq = self.model, self.model.nq
        q, v = x[:nq], x[nq:-1]
        tau = self._tau(t, q, v)
        a = m.forward_dynamics(q, v, tau, self.p, t=t)
        qdot = m.position_rate(q, v, self.p) if m.has_pose_map else v
        power = tau @ v
        if m.dissipates:
            power = power - float(m.dissipated_power(q, v, self.p))
        if m.timed:
            power = power + float(m.drive_power(q, v, self.p, t=t))
        return np.concatenate([qdot, a, [power]])

    def _steps(self, steps: int) -> None:
        """Integrate ``steps`` physics steps from (t, q, v) and add the inputs' work to
        :attr:`work`; raises on a numerical failure (nothing is changed then)."""
        m, h = self.model, self.h
        q, v, t = self.q, self.v, self.t
        work = 0.0
        kind = self._input.kind
        if self._c is not None:
            # a constant u: the whole frame in one C call (which evaluates τ = B(q) u at
            # every stage); one that changes in time or with the state is held per step
            chunks = (
                [(0, steps)] if kind in ("none", "constant") else [(k, 1) for k in range(steps)]
            )
            for k, count in chunks:
                tk = t + k * h
                # a driven system's C code reads the time as its last parameter
                p = m.params_at(self.p, tk) if m.timed else self.p
                res = self._c.rk4(q, v, p, h, count, u=self._u(tk, q, v))
                if res is None:
                    raise SingularMassMatrix("D(q) became singular")
                q, v, dw = res
                work += dw
        elif self.integrator == "midpoint":
            for k in range(steps):
                D = m.mass_matrix(q, self.p)
                z0 = np.concatenate([q, D @ v])
                z = midpoint_step(self._hamilton, t + k * h, z0, h)
                if self.model.input_names:
                    # z₁ = z₀ + h f(z_½): Δq = h q̇_½, so the work of the step is τ(z_½)ᵀ Δq
                    zm = (z0 + z) / 2
                    qm = zm[: m.nq]
                    vm = np.linalg.solve(m.mass_matrix(qm, self.p), zm[m.nq :])
                    work += float(self._tau(t + (k + 0.5) * h, qm, vm) @ (z[: m.nq] - q))
                q = z[: m.nq]
                v = np.linalg.solve(m.mass_matrix(q, self.p), z[m.nq :])
        else:  # the Runge–Kutta paths in Python carry W as one more state
            x = np.concatenate([q, v, [0.0]])
            if self.integrator == "rk45":
                x, _ = dopri45(self._rhs_work, t, x, t + steps * h, h=h)
                x[: m.nq] = m.normalize(x[: m.nq])
            else:
                for k in range(steps):
                    x = rk4_step(self._rhs_work, t + k * h, x, h)
                    if m.has_pose_map:
                        x[: m.nq] = m.normalize(x[: m.nq])
            q, v, work = x[: m.nq], x[m.nq : -1], float(x[-1])
        self.q, self.v, self.t = q, v, t + steps * h
        self.work += work

    def _hamilton(self, t: float, z: np.ndarray) -> np.ndarray:
        """(q̇, ṗ) with p = D(q) q̇ and ṗ = ∂L/∂q + τ (the midpoint rule's form)."""
        m, nq = self.model, self.model.nq
        q, mom = z[:nq], z[nq:]
        v = np.linalg.solve(m.mass_matrix(q, self.p), mom)
        return np.concatenate([v, m.dL_dq(q, v, self.p) + self._tau(t, q, v)])

    # --- stepping many sessions in one call (the ticker) ------------------------------------
    def plan_batch(self, wall_dt: float, h: float) -> tuple[int, np.ndarray] | None:
        """For the ticker's batched C stepping at the physics step ``h``: take this frame's
        whole steps off the time debt and return ``(steps, u)`` — or ``None`` when this
        session cannot be stepped that way (another integrator or step, an input u that
        changes within the frame): then call :meth:`advance`. ``(0, u)``: nothing to do
        this frame (paused, or less than a step due). Pair every plan of steps with
        :meth:`finish_batch`. The C code evaluates τ = B(q) u at every stage, so a
        constant u through a B that moves with q (the inverted pendulum's push) is
        batched too.
        """
        with self.lock:
            if self.playback is not None:
                self._advance_playback(wall_dt)
                return 0, self._no_input
            if self._c is None or self._input.kind not in ("none", "constant") or self.h != h:
                return None
            if not self.running:
                return 0, self._no_input
            steps = self._due_steps(wall_dt)
            if steps <= 0:
                return 0, self._no_input
            self._planned = (self.frame, self.q, self.v, self.t)
            return steps, self._u(self.t, self.q, self.v)

    def finish_batch(self, steps: int, work: float, q, v, singular: bool) -> None:
        """The result of the batched steps planned by :meth:`plan_batch` (what
        :meth:`advance` does after its own C call), with the inputs' work over the steps.
        A change in between — a PATCH, a reset, a drag — wins: the result is dropped."""
        with self.lock:
            planned, self._planned = self._planned, None
            if planned is None or planned[0] != self.frame:
                return
            _, q0, v0, t0 = planned
            if singular:
                self._stop(q0, v0, t0, f"paused at t = {t0:.4g} s: D(q) became singular")
                return
            self.work += work
            self.q, self.v, self.t = q, v, t0 + steps * self.h
            self._moved(q0, v0, t0)

    def advance(self, wall_dt: float) -> bool:
        """Integrate ``speed × wall_dt`` seconds (whole steps); True if the state moved."""
        with self.lock:
            if self.playback is not None:
                self._advance_playback(wall_dt)
                return False
            if not self.running:
                return False
            steps = self._due_steps(wall_dt)
            if steps <= 0:
                return False
            q, v, t = self.q, self.v, self.t
            try:
                with np.errstate(over="raise", invalid="raise"):
                    self._steps(steps)
            except (ArithmeticError, SingularMassMatrix, np.linalg.LinAlgError) as exc:
                # numpy's FloatingPointError and math's OverflowError (the scalar kernels)
                self._stop(q, v, t, f"paused at t = {t:.4g} s: {exc}")
                return True
            self._moved(q, v, t)
            return True

    def _due_steps(self, wall_dt: float) -> int:
        """Add ``speed × wall_dt`` to the time debt and take off the whole steps due."""
        self._debt += min(max(wall_dt, 0.0), MAX_FRAME) * self.speed
        steps = int(self._debt / self.h + 1e-9)
        if steps > 0:
            self._debt -= steps * self.h
        return steps

    def _moved(self, q, v, t) -> None:
        """After steps from (q, v, t): a new frame, or a pause there if the state blew up."""
        if not _finite_state(self.q, self.v):
            self._stop(q, v, t, f"paused at t = {t:.4g} s: the state became non-finite")
            return
        self.u = self._input_now()
        self.power = self._power_now()
        self.frame += 1
        if self._checks:
            self._frame_from = (self.frame, q, v, t)

    def _el_residual(self) -> tuple[float, float] | None:
        """The Euler–Lagrange residual over the last frame's steps and the size of its
        terms (:mod:`.derivation_check`), every :data:`EL_EVERY` frames; the last one in
        between; None when the state did not move by the integrator."""
        last = self._el
        if last is not None and self.frame - last[0] < EL_EVERY:
            return last[1], last[2]
        before = self._frame_from
        if before is None or before[0] != self.frame or self.t <= before[3]:
            return None if last is None else (last[1], last[2])
        _, q0, v0, t0 = before
        try:
            qm, vm = (q0 + self.q) / 2, (v0 + self.v) / 2
            tau = self._tau((t0 + self.t) / 2, qm, vm)
            with np.errstate(all="ignore"):
                r = euler_lagrange_residual(
                    self.model, self.p, q0, v0, self.q, self.v, self.t - t0, tau
                )
        except Exception:  # a strange state shows no residual
            return None
        if not (math.isfinite(r["residual"]) and math.isfinite(r["scale"])):
            return None
        self._el = (self.frame, r["residual"], r["scale"])
        return r["residual"], r["scale"]

    def _stop(self, q, v, t, warning: str) -> None:
        """Pause at the last good state (q, v, t) and say why."""
        self.q, self.v, self.t = q, v, t
        self.power = self._power_now()
        self.running = False
        self.warning = warning
        self.frame += 1
        log.info("session %s (%s): %s", self.id, self.system_id, warning)

    def set_energies(self, T: float, V: float, frame: int | None = None) -> None:
        """Store T, V of the current state and run the energy part of the blow-up check.

        ``frame`` is the :attr:`frame` the energies were computed at (the ticker computes
        them outside the lock); energies of a frame that has since moved on are dropped.
        """
        with self.lock:
            if frame is not None and frame != self.frame:
                return
            self._energy_frame = self.frame
            self.kinetic_energy, self.potential_energy = float(T), float(V)
            E = T + V
            if not math.isfinite(E):
                if self.running:  # velocities beyond any physical meaning
                    self.running = False
                    self.warning = f"paused at t = {self.t:.4g} s: the energy became non-finite"
                    self.frame += 1
                return
            if self._E0 is None:
                self._E0, self._W0 = E, self.work
                return
            if self._input.kind == "none" and self.running:
                scale = max(abs(self._E0), abs(T), 1e-9)
                # a drive does work: what may not grow is the energy beyond that work
                gain = E - self._E0 - (self.work - self._W0 if self.model.timed else 0.0)
                if gain > 0.1 * scale:
                    self.running = False
                    self.warning = (
                        f"paused at t = {self.t:.4g} s: the energy grew by "
                        f"{gain / scale:.0%} "
                        + (
                            "more than the drive's work"
                            if self.model.timed
                            else "without any input"
                        )
                        + " — the motion is too fast for this step; reset, or slow it down"
                    )
                    self.frame += 1

    def update_energies(self) -> None:
        """T and V of the current state, one state at a time (the ticker batches them)."""
        try:
            with self.lock:
                T, V = self.model.energies(self.q, self.v, self.p, t=self.t)
                self.set_energies(float(T), float(V))
        except Exception:  # energies of a strange state are not worth a crash
            log.debug("energies failed", exc_info=True)

    # --- reading ----------------------------------------------------------------------------
    def scene_params(self) -> np.ndarray:
        """A copy of the parameters as the 3D view's expressions take them: :attr:`p`, and
        for a driven system the session's time t last (its pivot moves with t)."""
        with self.lock:
            if not self.model.timed:  # (every viewer's frame: as cheap as p.copy())
                return self.p.copy()
            return np.array(self.model.params_at(self.p, self.t), float)

    def snapshot(self) -> dict[str, Any]:
        """The state as JSON-ready numbers (non-finite energies become ``None``).

        T and V are those of this very state (a reader between a step and the ticker's
        batched energies gets them computed here), so E − E(0) − W is never off by a frame.
        """
        with self.lock:
            if self._energy_frame != self.frame:
                self.update_energies()

            def num(x: float) -> float | None:
                return float(x) if math.isfinite(x) else None

            el = self._el_residual() if self._checks and self.running else None

            return {
                "id": self.id,
                "system": self.system_id,
                "t": self.t,
                "q": self.q.tolist(),
                "qd": self.v.tolist(),
                "u": self.u.tolist(),
                "power": num(self.power),
                "work": num(self.work),
                "kinetic_energy": num(self.kinetic_energy),
                "potential_energy": num(self.potential_energy),
                "running": self.running,
                "warning": self.warning,
                "speed": self.speed,
                "frame": self.frame,
                "params_version": self.geometry_version,
                "playback": None if self.playback is None else self.playback.state(),
                "el_residual": None if el is None else el[0],
                "el_scale": None if el is None else el[1],
            }

    def details(self) -> dict[str, Any]:
        """:meth:`snapshot` plus the settings (parameters, input, initial state, counts)."""
        out = self.snapshot()
        with self.lock:
            out.update(
                params=dict(self.params),
                input=self.input_config,
                integrator=self.integrator,
                q0=self.q0.tolist(),
                qd0=self.qd0.tolist(),
                viewers=self.viewers,
                streams=self.streams,
                scene_updates=self.scene_updates,
            )
        return out

"""What is asked: one motion to show (:class:`MotionJob`), and which piece of the model
an exercise's answer is (:class:`Piece`); :class:`NoModel` says why an answer makes none.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ...mechanics.spec import SystemSpec

__all__ = ["MAX_DURATION", "STEPS_PER_SECOND", "MotionJob", "NoModel", "Piece", "piece_of"]

MAX_DURATION = 10.0
"""Seconds of motion a request may ask for."""
STEPS_PER_SECOND = 200
"""RK4 steps per simulated second (5 ms: the course's systems swing at a few rad/s)."""


class NoModel(ValueError):
    """The answer cannot make a model of motion; ``str()`` is one sentence saying why and
    ``field`` what it is about: ``answer``, ``exercise_id`` (the exercise has no motion),
    ``duration``, ``q0``."""

    def __init__(self, message: str, field: str = "answer"):
        super().__init__(message)
        self.field = field


@dataclass(frozen=True)
class Piece:
    """Which piece of the model an exercise's answer is: ``kind`` and its indices.

    Kinds: ``equation`` (Euler–Lagrange equation i as ``lhs = rhs``), ``lhs`` (its left
    side ``(D q̈ + C q̇ + g)_i``, answering ``τ_i = …``), ``qdd`` (q̈_i), ``D`` (entry
    (i, j), or the whole matrix with no index), ``g`` and ``tau`` (entry i or the whole
    vector), ``dL_dq`` (entry i), ``T``, ``V``, ``L``, ``christoffel`` (Spong's c_ijk),
    ``christoffel_mls`` (MLS's Γ_ijk) and ``C`` (entry (i, j) of C(q, q̇)).
    """

    kind: str
    index: tuple[int, ...] = ()

    @property
    def whole(self) -> bool:
        return self.kind in ("D", "g", "tau") and not self.index


_RESULT_KIND = {
    "euler_lagrange": "equation",
    "equations": "lhs",
    "mass_matrix": "D",
    "D": "D",
    "gravity": "g",
    "g": "g",
    "generalized_forces": "tau",
    "tau": "tau",
    "dL_dq": "dL_dq",
    "kinetic_energy": "T",
    "T": "T",
    "potential_energy": "V",
    "V": "V",
    "lagrangian": "L",
    "L": "L",
    "christoffel": "christoffel",
    "christoffel_mls": "christoffel_mls",
    "coriolis_matrix": "C",
    "C": "C",
}
_INDICES = {"equation": 1, "lhs": 1, "D": 2, "g": 1, "tau": 1, "dL_dq": 1, "T": 0, "V": 0, "L": 0}
_INDICES |= {"christoffel": 3, "christoffel_mls": 3, "C": 2}
_REFERENCE = re.compile(r"\s*derivation\.([A-Za-z_]+)((?:\[\s*\d+\s*\])*)\s*")


def piece_of(expected_text: str) -> Piece | None:
    """The piece an exercise's ``answer:`` names, when it is a bare reference to a
    model result (``derivation.mass_matrix[0][1]``); None otherwise (a typed answer may
    still be a q̈: :func:`run` recognises that by value).

    >>> piece_of("derivation.euler_lagrange[1]"), piece_of("derivation.mass_matrix")
    (Piece(kind='equation', index=(1,)), Piece(kind='D', index=()))
    >>> piece_of("derivation.christoffel[0][1][0]"), piece_of("m g l") is None
    (Piece(kind='christoffel', index=(0, 1, 0)), True)
    """
    m = _REFERENCE.fullmatch(str(expected_text))
    if not m or m.group(1) not in _RESULT_KIND:
        return None
    kind = _RESULT_KIND[m.group(1)]
    index = tuple(int(i) for i in re.findall(r"\d+", m.group(2)))
    if len(index) == _INDICES[kind] or (kind in ("D", "g", "tau") and not index):
        return Piece(kind, index)
    return None


@dataclass(frozen=True)
class MotionJob:
    """One motion to show, as plain data (it pickles into a sandboxed worker).

    ``answer`` is the untrusted text; ``expected_text`` the exercise's ``answer:`` (a
    reference such as ``derivation.gravity[1]``, or a typed expression — then
    ``expected`` holds its value); ``names`` the symbols the answer may use;
    ``quantities`` what the prompt asks for by name (``theta_ddot = …`` answers it).
    """

    answer: str
    expected_text: str
    spec: SystemSpec
    names: tuple[str, ...]
    q0: tuple[float, ...]
    qd0: tuple[float, ...]
    duration: float = 2.0
    params: Mapping[str, float] = field(default_factory=dict)
    expected: Any = None
    quantities: tuple[str, ...] = ()
    latex_names: Mapping[str, str] = field(default_factory=dict)
    steps_per_second: int = STEPS_PER_SECOND

    @classmethod
    def for_exercise(
        cls,
        exercise: Any,
        spec: SystemSpec,
        answer: str,
        *,
        lesson_meta: Mapping[str, Any] | None = None,
        q0: Sequence[float] | None = None,
        qd0: Sequence[float] | None = None,
        duration: float | None = None,
    ) -> MotionJob:
        """The job for ``answer`` to a lesson's exercise (a
        :class:`~lagrangelab.content.exercise.Exercise`): the start state and duration as
        given, else the exercise's ``motion:`` settings, else the lesson's ``q0``/``qd0``
        (zeros where it has none) and 2 s."""
        meta = dict(lesson_meta or {})
        own = getattr(exercise, "motion", None) or {}
        n = spec.n

        def lesson_state(key: str) -> list[float]:
            # a lesson's state of the wrong length is its own error (``lessons check``)
            value = meta.get(key) or []
            return list(value) if len(value) == n else [0.0] * n

        start = q0 if q0 is not None else own.get("q0", lesson_state("q0"))
        rate = qd0 if qd0 is not None else own.get("qd0", lesson_state("qd0"))
        return cls(
            answer=answer,
            expected_text=exercise.expected_text,
            spec=spec,
            names=tuple(exercise.ranges),
            q0=tuple(float(x) for x in start),
            qd0=tuple(float(x) for x in rate),
            duration=float(duration if duration is not None else own.get("duration", 2.0)),
            params=dict(meta.get("params") or {}),
            expected=exercise.expected,
            quantities=tuple(exercise.quantities),
            latex_names=dict(exercise.latex_names),
        )

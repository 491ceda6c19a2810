"""What a live session would refuse in a lesson's starting state, asked before any student.

A lesson's front matter sets the session it opens with: parameters, the initial rates
``qd0`` and an input (a time function or a controller). ``lagrangelab lessons check``
asks this module — the simulation stage, whose rules these are — instead of building
the models itself, so the lesson layer needs no numerics of its own and the check can
never drift from what :class:`~.session.Session` accepts.

>>> import lagrangelab as ll
>>> der = ll.derive(ll.load_system("planar_elbow"))
>>> start_problems(der, qd0=[0.0])
[('qd0', "'qd0' has 1 entries; planar_elbow has 2")]
>>> start_problems(der, qd0=[0.0, 0.0], input={"type": "pd", "kp": -1})
[('input', 'input.kp: gains kp and kd must be ≥ 0')]
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from ..numeric.inputs import InputError, make_input
from ..numeric.model import compile_model

__all__ = ["start_problems"]


def start_problems(
    der,
    *,
    qd0: Sequence[float] | None = None,
    input: Mapping | None = None,
    params: Mapping[str, float] | None = None,
) -> list[tuple[str, str]]:
    """``(key, message)`` for each part of a starting state a session would refuse; ``key``
    is the front-matter key it is written under (``qd0``, ``input``).

    ``qd0`` must have one rate per velocity of the compiled model (six for the free body,
    whose seven pose coordinates have a six-component twist); ``input`` must build with
    the system's defaults updated by ``params``.
    """
    spec = der.spec
    model = compile_model(der)
    problems: list[tuple[str, str]] = []
    if qd0 is not None and len(qd0) != model.n:
        problems.append(("qd0", f"'qd0' has {len(qd0)} entries; {spec.id} has {model.n}"))
    if input:
        try:
            make_input(model, input, {**spec.defaults(), **(params or {})})
        except InputError as exc:
            problems.append(("input", f"input.{exc.field}: {exc}"))
    return problems

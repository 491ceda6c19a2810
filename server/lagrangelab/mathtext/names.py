"""The names an expression may use: the declared symbols and their aliases, the functions,
the Greek letters, and the one way (if any) a run of letters splits into declared names.

``l_c1`` = ``l_{c1}`` = ``lc1``, ``θ`` = ``theta``; ``m2l1`` is ``m2·l1`` when that is the
only way to read it.

>>> import sympy as sp
>>> m2, l1, lc1 = sp.symbols("m2 l1 lc1")
>>> names = Names({"m2": m2, "l1": l1, "l_c1": lc1})
>>> names.lookup("lc1"), names.split("m2l1"), names.allowed
(lc1, [m2, l1], 'l1, l_c1, m2, pi')
"""

from __future__ import annotations

from collections.abc import Mapping

import sympy as sp

__all__ = ["FUNCTIONS", "GREEK", "Names", "alias_key"]

FUNCTIONS = {
    "sin": sp.sin,
    "cos": sp.cos,
    "tan": sp.tan,
    "cot": sp.cot,
    "sec": sp.sec,
    "csc": sp.csc,
    "asin": sp.asin,
    "acos": sp.acos,
    "atan": sp.atan,
    "arcsin": sp.asin,
    "arccos": sp.acos,
    "arctan": sp.atan,
    "sinh": sp.sinh,
    "cosh": sp.cosh,
    "tanh": sp.tanh,
    "exp": sp.exp,
    "log": sp.log,
    "ln": sp.log,
    "sqrt": sp.sqrt,
    "abs": sp.Abs,
}
GREEK = {
    "α": "alpha",
    "β": "beta",
    "γ": "gamma",
    "δ": "delta",
    "ε": "epsilon",
    "ζ": "zeta",
    "η": "eta",
    "θ": "theta",
    "ι": "iota",
    "κ": "kappa",
    "λ": "lambda",
    "μ": "mu",
    "ν": "nu",
    "ξ": "xi",
    "π": "pi",
    "ρ": "rho",
    "σ": "sigma",
    "τ": "tau",
    "υ": "upsilon",
    "φ": "phi",
    "ϕ": "phi",
    "χ": "chi",
    "ψ": "psi",
    "ω": "omega",
    "Δ": "Delta",
    "Θ": "Theta",
    "Φ": "Phi",
    "Ω": "Omega",
    "Γ": "Gamma",
    "Λ": "Lambda",
}


def alias_key(name: str) -> str:
    """Alias key: Greek letters spelled out, no underscores or braces, lower-cased dots."""
    for g, word in GREEK.items():
        name = name.replace(g, word)
    return name.replace("_", "").replace("{", "").replace("}", "")


class Names:
    """The declared ``symbols`` and the ``quantities`` (names of what an exercise asks for,
    see :class:`lagrangelab.mathtext.parser.Parser`), under their names and alias keys."""

    def __init__(
        self,
        symbols: Mapping[str, sp.Symbol],
        quantities: Mapping[str, sp.Symbol] | None = None,
    ) -> None:
        self.symbols = dict(symbols)
        self.quantities = {n: s for n, s in (quantities or {}).items() if n not in self.symbols}
        self._alias: dict[str, sp.Symbol] = {}
        for name, sym in (*self.symbols.items(), *self.quantities.items()):
            for key in {name, alias_key(name)}:
                self._alias.setdefault(key, sym)
            # q1_dot ↔ q1dot ↔ dot(q1): the dotted forms are reached through \dot too
        self.only_alone = set(self.quantities.values())
        """The quantities' symbols: each may only stand alone on one side of ``=``."""
        self.allowed = ", ".join([*sorted(self.symbols), "pi"])
        """The names an error message lists."""
        # the names that ``split`` may use, longest first (a run-together ``m2l1``)
        self._split_names = sorted(
            (
                k
                for k in self._alias
                if k and k == alias_key(k) and self._alias[k] in self.symbols.values()
            ),
            key=len,
            reverse=True,
        )

    def lookup(self, *keys: str) -> sp.Symbol | None:
        """The symbol of the first of ``keys`` that is a name or an alias key, or None."""
        for key in keys:
            sym = self._alias.get(key)
            if sym is not None:
                return sym
        return None

    def split(self, key: str) -> list[sp.Symbol] | None:
        """The unique way to write ``key`` as declared names in a row, or None.

        Dynamic programming from the end: ``ways[i]`` is the number of ways (counted up
        to 2: only "none", "one" and "several" matter) to write ``key[i:]``, and ``first[i]``
        the name that starts the way when there is one. Each position tries each name
        once: len(key) × len(names) comparisons, where a search of all ways takes time
        exponential in the length (``aaa…ab`` with the names ``a``, ``aa``, … ``a``×30).
        """
        if len(key) > 40:
            return None
        n = len(key)
        ways = [0] * n + [1]
        first: list[str | None] = [None] * (n + 1)
        for i in range(n - 1, -1, -1):
            for k in self._split_names:
                if ways[i] > 1:
                    break
                if ways[i + len(k)] if key.startswith(k, i) else 0:
                    ways[i] = min(2, ways[i] + ways[i + len(k)])
                    first[i] = k
        if ways[0] != 1:
            return None
        out: list[sp.Symbol] = []
        i = 0
        while i < n:
            name = first[i]
            assert name is not None  # ways[i] == 1 on the one way through: a name starts here
            out.append(self._alias[name])
            i += len(name)
        return out

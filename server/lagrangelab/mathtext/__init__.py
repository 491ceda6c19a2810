"""The safe math parser: student answers and lesson expressions → sympy, without ``eval``.

A leaf of the package (it imports sympy and the standard library only): the exercises
read student answers with it, the symbolic core and the YAML systems read lesson
expressions with it, and neither has to import the other to do so.

``sympify``, ``parse_expr`` and every sympy function that accepts a string run Python code
(``parse_expr`` with an empty ``global_dict`` still reaches ``os``), and sympy's default
names collide with physics (``I`` is the imaginary unit, ``E``, ``S``, ``N``, ``Q``,
``beta``, ``gamma``, ``lambda`` are functions or constants). This package has its own
tokenizer and a Pratt (precedence-climbing) parser that builds sympy objects directly from
a whitelist:

* numbers (``2``, ``0.5``, ``1e-3``), ``pi``;
* the declared symbols only, under their name or an alias: ``theta_dot``, ``θ``,
  ``\\dot{\\theta}``, ``l_c1`` = ``l_{c1}`` = ``lc1``; an undeclared run of letters that
  splits into declared symbols in exactly one way is their product (``m2l1`` = m2·l1);
* ``+ - * / ^ **``, implicit multiplication (``2 l1 lc2 cos(q2)``), parentheses;
* the functions sin, cos, tan, cot, sec, csc, asin, acos, atan, sinh, cosh, tanh, exp,
  log/ln, sqrt, abs;
* ``=`` for an equation, ``[a, b]`` for a vector, ``[[a, b], [c, d]]`` or ``[a, b; c, d]``
  for a matrix;
* a LaTeX subset: ``\\frac{a}{b}``, ``\\sqrt{x}``, ``\\cos``, ``\\dot{q}_1``, ``\\ddot{}``,
  ``l_{c1}``, ``\\left( \\right)``, ``\\cdot``, ``\\times``, ``x^{2}``, Greek letters.

Inputs are bounded so that no answer, and no lesson file, can make the server spin: the
length, the nesting depth, the number of parts, the digits of a literal, its power of ten
(``1e999999999`` is refused before 10^999999999 is built), the exponent of a power and the
size of every number the parser computes (``9^9^9^9``, ``((10^6)^3)^3…``, ``1e300 · 1e300 ·
…`` are refused before sympy multiplies them out). Run-together names are split by dynamic
programming, in time linear in the number of declared names for each character.

A :class:`ParseError` carries the span of the offending text (``start``, ``end``: offsets
into the text as typed, in characters), so a page can highlight it.

The modules, in the order a text goes through them: :mod:`.tokens` (normalized characters,
tokens, numeric literals), :mod:`.grammar` (operators and brackets), :mod:`.parser` (names,
functions, LaTeX, ``=``; the entry point :class:`.parser.Parser`), with :mod:`.names` (the
declared symbols and their aliases), :mod:`.bounds` (the size of every number built) and
:mod:`.errors` (:class:`.errors.ParseError` and its span).

>>> import sympy as sp
>>> from lagrangelab.mathtext.parser import Parser
>>> q2, l1, lc2, m2 = sp.symbols("q2 l1 lc2 m2")
>>> p = Parser({"q2": q2, "l1": l1, "lc2": lc2, "m2": m2})
>>> p.parse("2 l1 lc2 cos(q2)")
2*l1*lc2*cos(q2)
>>> p.parse(r"\\frac{m_2 l_1}{2} \\cos{q_2}")
l1*m2*cos(q2)/2
>>> p.parse("I")
Traceback (most recent call last):
...
lagrangelab.mathtext.errors.ParseError: unknown name 'I' at column 1; allowed: l1, lc2, m2, q2, pi
"""

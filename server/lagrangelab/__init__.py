"""Lagrange Lab: derive, simulate and teach the dynamics of mechanical systems.

>>> import lagrangelab as ll
>>> spec = ll.load_system("inverted_pendulum")
>>> der = ll.derive(spec, cache=False)
>>> der.mass_matrix, der.generalized_forces
(Matrix([[l**2*m]]), Matrix([[-f*l*cos(theta)]]))
"""

from .mechanics import Derivation, SpecError, SystemSpec, derive
from .numeric.model import CompiledModel
from .numeric.model import compile_model as compile
from .systems import list_systems, load_system

__all__ = [
    "CompiledModel",
    "Derivation",
    "SpecError",
    "SystemSpec",
    "compile",
    "derive",
    "list_systems",
    "load_system",
]
__version__ = "0.1.0"

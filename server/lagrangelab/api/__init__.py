"""The HTTP layer: FastAPI routers and the pydantic schemas that document the contract.

Thin by design (DESIGN.md): a route loads a spec, calls the pipeline (``derive``,
``export``) and returns plain data. ``api_router`` collects every router under ``/api``.
"""

from .main import api_router

__all__ = ["api_router"]

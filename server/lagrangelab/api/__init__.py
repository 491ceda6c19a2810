"""The HTTP layer: FastAPI routers and the pydantic schemas that document the contract.

Thin by design (DESIGN.md): a route loads a spec, calls the pipeline (``derive``,
``export``) and returns plain data. :data:`.main.api_router` collects every router under
``/api``. This file imports nothing: a module that needs one part of the layer (the viewer
proxy needs :func:`.guards.origin_allowed`) does not start every route with it, and so
cannot come back to itself through a route that imports it.
"""

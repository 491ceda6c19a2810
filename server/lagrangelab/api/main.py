"""``api_router``: every resource's router, mounted by :func:`lagrangelab.app.create_app`."""

from __future__ import annotations

from fastapi import APIRouter

from .routes import (
    action,
    dynamics,
    exercises,
    grasp,
    identify,
    lessons,
    motion,
    puma,
    sessions,
    systems,
)

api_router = APIRouter(prefix="/api")
api_router.include_router(systems.router)
api_router.include_router(dynamics.router)
api_router.include_router(sessions.router)
api_router.include_router(lessons.router)
api_router.include_router(exercises.router)
api_router.include_router(motion.router)
api_router.include_router(action.router)
api_router.include_router(identify.router)
api_router.include_router(puma.router)
api_router.include_router(grasp.router)

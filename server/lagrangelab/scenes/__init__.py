"""The 3D view: what to draw for a system (:mod:`.description`, pure data) and its viser
scene (:mod:`.viser_scene`), one per browser session (:mod:`.hub`)."""

from __future__ import annotations

from .description import CompiledScene, SceneDescription, compile_scene, describe

__all__ = ["CompiledScene", "SceneDescription", "compile_scene", "describe"]

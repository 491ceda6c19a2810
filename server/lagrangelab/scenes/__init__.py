"""The 3D view: what to draw for a system (:mod:`.description`, pure data, from the look
its module declares or the generic drawings), compiled to numpy (:mod:`.compiled`), and
its viser scene (:mod:`.viser_scene`), one per browser session (:mod:`.hub`)."""

from __future__ import annotations

from .compiled import CompiledScene, compile_scene
from .description import SceneDescription, describe

__all__ = ["CompiledScene", "SceneDescription", "compile_scene", "describe"]

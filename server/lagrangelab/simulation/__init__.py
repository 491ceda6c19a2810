"""Live sessions: one simulation per browser session, stepped at the display rate.

:class:`~.session.Session` holds a system's parameters, input, state, play/pause and speed;
:class:`~.manager.SessionManager` steps all of them on one ticker thread, batching the
sessions of one system, and expires idle ones.
"""

from __future__ import annotations

from .manager import SessionLimit, SessionManager
from .session import Session, SessionError

__all__ = ["Session", "SessionError", "SessionLimit", "SessionManager"]

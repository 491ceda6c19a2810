"""``/api/sessions``: live simulations with a 3D view and a state stream.

* ``POST /api/sessions {system, params?, q0?, qd0?, integrator?, input?, running?, speed?,
  resume?}`` → ``{id, viewer_url, stream_url, …state}``; ``resume: {t, q, qd}`` carries
  on from that state (a page rebuilding the session a restarted server lost);
* ``GET /api/sessions/{id}`` → ``{t, q, qd, u, power, work, kinetic_energy,
  potential_energy, running, warning, …}`` (``power`` = τᵀ q̇ of the inputs, ``work`` =
  ∫ power dt since the last restart);
* ``PATCH /api/sessions/{id}`` with any of ``{params, input, q0, qd0, running, reset,
  speed}``: parameters and inputs change the running motion; ``q0``/``qd0``/``reset``
  restart from the initial state;
* ``DELETE /api/sessions/{id}``;
* ``PUT /api/sessions/{id}/playback {t, expected, answer, time?, playing?}``: the view
  plays back two computed motions — the true system along ``expected``, a translucent
  ghost along ``answer`` ("See your answer move") — instead of the live one, which waits
  paused; ``PATCH`` it with ``{time?, playing?}`` (the overlay's play/pause and scrubber),
  ``GET`` it (``ghosts``: the views drawing the ghost), ``DELETE`` it to resume;
* ``WS /api/sessions/{id}/stream``: the state as JSON text messages at the display rate.

Validation as in the dynamics API: 422 ``{detail: [{loc, msg}]}`` naming the field and
the allowed range; an unknown session id is a 404 (an unknown system too).

One client (address and browser id, :func:`~lagrangelab.api.deps.client_of`) may create
``Settings.session_limit`` sessions per ``session_window`` seconds and hold
``sessions_per_client`` live ones (429 past either). A session stays alive while a 3D view
or a stream is attached or a ``PATCH`` changes it; a ``GET`` does not renew it. The stream
accepts only a page of this app (``Origin``, :func:`~lagrangelab.api.guards.origin_allowed`;
else close code 4403) and messages of at most ``Settings.ws_max_size`` bytes (else 1009).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Request, Response, WebSocket
from starlette.websockets import WebSocketDisconnect

from ...numeric.inputs import InputError
from ...simulation.manager import SessionLimit, SessionManager
from ...simulation.playback import Playback, PlaybackError
from ...simulation.session import Session, SessionError
from ...viewer import viewer_url
from ..deps import client_of, get_system
from ..errors import NotFound, TooManyRequests, invalid_body
from ..guards import origin_allowed
from ..ratelimit import RateLimiter, retry_after
from ..schemas.sessions import (
    PlaybackIn,
    PlaybackOut,
    PlaybackPatch,
    SessionCreated,
    SessionIn,
    SessionPatch,
    SessionState,
    TickerOut,
)
from ..services.models import MODELS
from ..services.validation import check_params, check_q0, check_resume, check_vector, input_error

log = logging.getLogger(__name__)

router = APIRouter(prefix="/sessions", tags=["sessions"])


def get_manager(request: Request) -> SessionManager:
    return request.app.state.sessions


ManagerDep = Annotated[SessionManager, Depends(get_manager)]
ERRORS = {
    404: {"description": "unknown session or system"},
    422: {"description": "a field has the wrong length or is out of range"},
}


def _session(manager: SessionManager, session_id: str) -> Session:
    s = manager.find(session_id)
    if s is None:
        raise NotFound(f"no session {session_id!r} (it may have expired)")
    return s


def _names(s: Session, velocities: bool = False) -> str:
    return ", ".join(s.model.velocity_names if velocities else s.model.coordinate_names)


@router.post(
    "", response_model=SessionCreated, status_code=201, responses=ERRORS, summary="Start one"
)
def create_session(body: SessionIn, request: Request, manager: ManagerDep) -> dict[str, Any]:
    """Start a live simulation of a built-in system; open ``viewer_url`` to see it."""
    owner = client_of(request)
    limiter: RateLimiter = request.app.state.session_limiter
    wait = limiter.hit(*owner, "session")
    if wait is not None:
        raise TooManyRequests(
            f"Too many new sessions: at most {limiter.limit} every {limiter.window:g} s. "
            f"Try again in {retry_after(wait)} s.",
            retry_after(wait),
        )
    spec = get_system(body.system)
    model = MODELS.get(spec)
    params = check_params(spec, body.params)
    q0 = check_q0(model, body.q0)
    qd0 = check_vector("qd0", body.qd0, model.n, ", ".join(model.velocity_names))
    resume = (
        check_resume(model, body.resume.q, body.resume.qd, body.resume.t)
        if body.resume is not None
        else None
    )
    try:
        s = manager.create(
            model,
            owner=owner,
            params=params,
            q0=q0,
            qd0=qd0,
            integrator=body.integrator,
            input=body.input,
            # a rebuilt session starts paused: no tick runs from (q0, qd0) before it resumes
            running=body.running and resume is None,
            speed=body.speed,
        )
    except SessionLimit as exc:
        raise TooManyRequests(str(exc)) from exc
    except SessionError as exc:
        raise invalid_body([exc.field], str(exc)) from exc
    except (InputError, TypeError, ValueError) as exc:
        raise input_error(exc) from exc
    if resume is not None:
        try:
            s.resume(*resume)
        except SessionError as exc:
            manager.delete(s.id)
            raise invalid_body(["resume"], str(exc)) from exc
        if body.running:
            s.configure(running=True)
    out = s.details()
    out["viewer_url"] = viewer_url(request, s.id)
    base = str(request.base_url).rstrip("/").replace("http", "ws", 1)
    out["stream_url"] = f"{base}/api/sessions/{s.id}/stream"
    return out


@router.get("", response_model=TickerOut, summary="How the session ticker keeps up")
def ticker_stats(manager: ManagerDep) -> dict[str, Any]:
    """Counts of the shared 60 Hz ticker (no session ids: they are the viewers' keys)."""
    st = manager.stats
    return {
        "sessions": len(manager),
        "frames": st.frames,
        "late": st.late,
        "late_fraction": st.late_fraction,
        "mean_tick_ms": 1e3 * st.busy / st.frames if st.frames else 0.0,
        "worst_tick_ms": 1e3 * st.worst,
        "busy_seconds": st.busy,
        "cpu_seconds": st.cpu,
        "recent_ms": st.recent_ms(),
    }


@router.get("/{session_id}", response_model=SessionState, responses=ERRORS, summary="State")
def read_session(session_id: str, manager: ManagerDep) -> dict[str, Any]:
    """The current state and settings. Reading does not keep the session alive (a view,
    a stream or a ``PATCH`` does)."""
    return _session(manager, session_id).details()


@router.patch("/{session_id}", response_model=SessionState, responses=ERRORS, summary="Change")
def patch_session(session_id: str, body: SessionPatch, manager: ManagerDep) -> dict[str, Any]:
    """Change parameters or input live, restart from a new initial state, play, pause."""
    s = _session(manager, session_id)
    spec = s.spec
    params = None
    if body.params:
        checked = check_params(spec, body.params)  # 422 naming the parameter and range
        params = {k: checked[k] for k in body.params}
    q0 = check_q0(s.model, body.q0)
    qd0 = check_vector("qd0", body.qd0, s.model.n, _names(s, True))
    fields = body.model_fields_set
    try:
        s.configure(
            params=params,
            input=(body.input or None) if "input" in fields else False,
            q0=q0,
            qd0=qd0,
            running=body.running,
            reset=body.reset,
            speed=body.speed,
        )
    except SessionError as exc:
        raise invalid_body([exc.field], str(exc)) from exc
    except (InputError, TypeError, ValueError) as exc:
        raise input_error(exc) from exc
    return s.details()


@router.delete("/{session_id}", status_code=204, responses=ERRORS, summary="End one")
def delete_session(session_id: str, manager: ManagerDep) -> Response:
    if not manager.delete(session_id):
        raise NotFound(f"no session {session_id!r} (it may have expired)")
    return Response(status_code=204)


def _playback_out(request: Request, s: Session, pb: Playback) -> dict[str, Any]:
    hub = getattr(request.app.state, "viewer", None)
    ghosts = hub.ghosts_of(s.id) if hub is not None and hub.running else 0
    with s.lock:
        return {**pb.state(), "ghosts": ghosts}


PLAYBACK_ERRORS = {**ERRORS, 404: {"description": "unknown session, or no playback"}}


@router.put(
    "/{session_id}/playback", response_model=PlaybackOut, responses=ERRORS, summary="Play back"
)
def start_playback(
    session_id: str, body: PlaybackIn, request: Request, manager: ManagerDep
) -> dict[str, Any]:
    """Show two computed motions in the session's view — the true one, and the answer's as
    a ghost — instead of the live motion (which pauses until ``DELETE``). Numbers only;
    one playback per session (a new one replaces it)."""
    s = _session(manager, session_id)
    try:
        pb = Playback(
            body.t, body.expected, body.answer, nq=s.model.nq, time=body.time, playing=body.playing
        )
    except PlaybackError as exc:
        raise invalid_body([exc.field], str(exc)) from exc
    s.start_playback(pb)
    return _playback_out(request, s, pb)


def _playback(s: Session) -> Playback:
    pb = s.playback
    if pb is None:
        raise NotFound(f"session {s.id!r} plays nothing back")
    return pb


@router.get(
    "/{session_id}/playback", response_model=PlaybackOut, responses=PLAYBACK_ERRORS, summary="Where"
)
def read_playback(session_id: str, request: Request, manager: ManagerDep) -> dict[str, Any]:
    s = _session(manager, session_id)
    return _playback_out(request, s, _playback(s))


@router.patch(
    "/{session_id}/playback", response_model=PlaybackOut, responses=PLAYBACK_ERRORS, summary="Seek"
)
def seek_playback(
    session_id: str, body: PlaybackPatch, request: Request, manager: ManagerDep
) -> dict[str, Any]:
    """Play, pause, or go to a time of the playback (the overlay's controls)."""
    s = _session(manager, session_id)
    pb = s.seek_playback(body.time, body.playing)
    return _playback_out(request, s, _playback(s) if pb is None else pb)


@router.delete(
    "/{session_id}/playback", status_code=204, responses=PLAYBACK_ERRORS, summary="Resume"
)
def end_playback(session_id: str, manager: ManagerDep) -> Response:
    """Back to the live motion (running again if it ran before the playback)."""
    if not _session(manager, session_id).end_playback():
        raise NotFound(f"session {session_id!r} plays nothing back")
    return Response(status_code=204)


@router.websocket("/{session_id}/stream")
async def stream_session(ws: WebSocket, session_id: str) -> None:
    """Push the state (JSON, as ``GET`` without the settings) after every display frame
    that changed it. An unknown id closes the socket with code 4404."""
    settings = ws.app.state.settings
    if not origin_allowed(ws.scope, settings.public_origins):
        await ws.close(code=4403, reason="another site's page may not open this stream")
        return
    manager: SessionManager = ws.app.state.sessions
    s = manager.find(session_id)
    if s is None:
        await ws.close(code=4404, reason="no such session")
        return
    await ws.accept()
    wake = asyncio.Event()
    latest: list[dict | None] = [s.snapshot()]

    def on_state(snap: dict | None) -> None:
        # on this loop; the ticker takes the snapshot after the frame (with its
        # energies), so the loop never waits for the session's lock, which the ticker
        # holds while it steps
        latest[0] = snap
        wake.set()

    watcher = (asyncio.get_running_loop(), on_state)
    s.stream_opened(watcher)

    async def drain() -> None:  # the browser may send nothing; this sees it leave
        while True:
            msg = await ws.receive()
            if msg["type"] == "websocket.disconnect":
                return
            data = msg.get("bytes") or msg.get("text") or ""
            if len(data) > settings.ws_max_size:  # the server's own cap is the backstop
                await ws.close(code=1009, reason="message too big")
                return

    reader = asyncio.create_task(drain())
    last = -1
    try:
        while not reader.done():
            snap = latest[0]
            if snap is None or manager.find(session_id) is None:
                await ws.close(code=4404, reason="the session has ended")
                break
            if snap["frame"] != last:
                last = snap["frame"]
                await ws.send_text(json.dumps(snap))
            waiter = asyncio.create_task(wake.wait())
            await asyncio.wait({waiter, reader}, return_when=asyncio.FIRST_COMPLETED)
            waiter.cancel()
            wake.clear()
    except (WebSocketDisconnect, RuntimeError):
        pass  # the client went away mid-send
    finally:
        reader.cancel()
        with contextlib.suppress(asyncio.CancelledError, WebSocketDisconnect, Exception):
            await reader
        s.stream_closed(watcher)

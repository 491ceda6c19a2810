"""The ``lagrangelab`` command: ``serve``, ``derive SYSTEM``, ``cache clear`` and ``openapi``.

::

    lagrangelab serve [--host 127.0.0.1] [--port 8000] [--no-warm] [--reload-content]
    lagrangelab serve --workers N [--worker-port PORT] [--runtime-dir PATH] [--no-nginx]
    lagrangelab nginx-config --workers N [--host H] [--port P] [--worker-port PORT]
    lagrangelab derive planar_elbow [--format text|latex|json] [--no-cache] [--lessons PATH]
    lagrangelab cache clear
    lagrangelab openapi > openapi.json

``serve`` runs uvicorn with the limits of :func:`server_config` (header and keep-alive
timeouts, a connection cap, websocket message size; ``docs/security.md``); with
``--workers N`` it supervises N such processes behind nginx (:mod:`lagrangelab.supervisor`,
``docs/deploy.md``), and ``nginx-config`` prints that nginx's config
(:mod:`lagrangelab.nginx`).
``openapi`` writes the HTTP API's OpenAPI schema (what ``/openapi.json`` serves) on
stdout; ``make api-types`` turns it into the pages' types, ``web/js/api-types.d.ts``.
``derive`` writes the result on stdout and nothing else there; progress (for derivations
longer than a second) and errors go to stderr. Exit codes: 0 success, 2 bad usage or an
unknown system.
"""

from __future__ import annotations

import argparse
import itertools
import json
import logging
import os
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

import sympy as sp

from .export import derivation_to_dict
from .mechanics import Derivation, derive
from .mechanics.simplify import is_small
from .mechanics.steps import LATEX_OPS
from .nginx import WorkerLayout, nginx_config
from .systems import UnknownSystem, load_system, module_ids
from .systems.yaml_loader import ContentError, lessons_root

__all__ = ["Progress", "main"]

PROG = "lagrangelab"


# --- progress --------------------------------------------------------------------------------
class Progress:
    """A progress display on a stream, shown only once the work has lasted ``delay`` seconds.

    Use as the ``progress=`` callback of :func:`lagrangelab.derive` (``cb(stage, fraction)``)
    inside a ``with`` block. On a terminal a bar is redrawn in place with a spinner; on a
    pipe or a log file one plain line is written per stage. A cached derivation returns
    before the delay and prints nothing.
    """

    SPIN = "|/-\\"
    WIDTH = 24

    def __init__(self, label: str, stream: TextIO | None = None, *, delay: float = 1.0):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.delay = delay
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.stage = "starting"
        self.fraction = 0.0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._shown = False
        self._last_stage: str | None = None
        self._start = 0.0
        self._thread = threading.Thread(target=self._run, name="lagrangelab-progress", daemon=True)

    def __call__(self, stage: str, fraction: float) -> None:
        with self._lock:
            self.stage, self.fraction = stage, max(0.0, min(1.0, float(fraction)))

    def __enter__(self) -> Progress:
        self._start = time.perf_counter()
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        if self._shown:
            elapsed = time.perf_counter() - self._start
            end = "done" if exc[0] is None else "failed"
            if self.tty:
                self.stream.write("\r\x1b[K")
            self.stream.write(f"{self.label}: {end} in {elapsed:.1f} s\n")
            self.stream.flush()

    def _run(self) -> None:
        if self._stop.wait(self.delay):
            return
        self._shown = True
        for spin in itertools.cycle(self.SPIN):
            self._draw(spin)
            if self._stop.wait(0.1 if self.tty else 0.5):
                return

    def _draw(self, spin: str) -> None:
        with self._lock:
            stage, fraction = self.stage, self.fraction
        elapsed = time.perf_counter() - self._start
        if self.tty:
            filled = round(fraction * self.WIDTH)
            bar = "#" * filled + "-" * (self.WIDTH - filled)
            self.stream.write(
                f"\r\x1b[K{spin} {self.label} [{bar}] {fraction:4.0%} {stage} ({elapsed:.0f} s)"
            )
            self.stream.flush()
        elif stage != self._last_stage:
            self.stream.write(f"{self.label}: {stage} ({fraction:.0%}, {elapsed:.0f} s)\n")
            self.stream.flush()
        self._last_stage = stage


# --- output formats --------------------------------------------------------------------------
def _plain(e: sp.Basic) -> str:
    if is_small(e, LATEX_OPS):
        return str(e)
    return f"<{sp.count_ops(e)} operations; --format json has the full expression>"


def _matrix_lines(name: str, M: sp.MatrixBase) -> list[str]:
    if 0 in M.shape:
        return [f"{name} = (empty, {M.rows}x{M.cols})"]
    if M.cols == 1:
        body = [f"  [{_plain(e)}]" for e in M]
    else:
        body = [
            "  [" + ", ".join(_plain(M[r, c]) for c in range(M.cols)) + "]" for r in range(M.rows)
        ]
    return [f"{name} =", *body]


def format_text(der: Derivation) -> str:
    """Steps as title + sentence, then D, C, g, B, the equations and the checks."""
    spec = der.spec
    out = [f"{spec.title} ({spec.id})"]
    out.append("coordinates: " + ", ".join(f"{c.name} [{c.unit}]" for c in spec.coordinates))
    out.append(
        "parameters: "
        + ", ".join(
            f"{p.name} = {p.default:g}" + (f" {p.unit}" if p.unit else "") for p in spec.parameters
        )
    )
    out.append("inputs: " + (", ".join(f"{i.name} [{i.unit}]" for i in spec.inputs) or "none"))
    out.append("")
    for k, step in enumerate(der.steps, 1):
        out += [f"{k}. {step.title}", f"   {step.text}"]
    out += ["", "Results: D(q) q_ddot + C(q, q_dot) q_dot + g(q) = tau = B(q) u", ""]
    out += _matrix_lines("D(q)", der.mass_matrix)
    out += _matrix_lines("C(q, q_dot)", der.coriolis_matrix)
    out += _matrix_lines("g(q)", der.gravity)
    out += _matrix_lines("B(q)", der.input_matrix)
    try:
        lhs = der.equations
    except (ValueError, TypeError):
        lhs = None
    if lhs is not None:
        out.append("equations (left = right):")
        for e, t in zip(lhs, der.generalized_forces, strict=True):
            out.append(f"  {_plain(e)} = {_plain(t)}")
    if der.regressor is not None and der.regressor.ok:
        out.append("theta = (" + ", ".join(map(str, der.regressor.theta)) + ")")
    out += ["", "Checks:"]
    for c in der.checks.values():
        mark = "ok  " if c.ok else "FAIL"
        out.append(f"  [{mark}] {c.name} ({c.method}{'; ' + c.detail if c.detail else ''})")
    return "\n".join(out) + "\n"


def format_latex(der: Derivation) -> str:
    """Each step as a ``%`` comment (title and sentence) and a display-math block."""
    out = [f"% {der.spec.title} ({der.spec.id}) — Lagrange Lab"]
    for step in der.steps:
        out += ["", f"% {step.title}: {step.text}", r"\[", step.latex, r"\]"]
    return "\n".join(out) + "\n"


# --- commands --------------------------------------------------------------------------------
def _unknown(system_id: str) -> int:
    print(f"{PROG}: {UnknownSystem(system_id)}", file=sys.stderr)
    print(
        f"{PROG}: a course's own YAML systems are found under its folder: "
        f"{PROG} derive --lessons PATH {system_id} (or set LAGRANGELAB_LESSONS=PATH; "
        f"now {lessons_root()})",
        file=sys.stderr,
    )
    return 2


def _cmd_derive(args: argparse.Namespace) -> int:
    if args.lessons is not None:
        folder = Path(args.lessons)
        if not folder.is_dir():
            print(f"{PROG}: --lessons {folder}: no such folder", file=sys.stderr)
            return 2
        # the systems registry reads the course folder from the environment
        os.environ["LAGRANGELAB_LESSONS"] = str(folder.resolve())
    try:
        spec = load_system(args.system)
    except UnknownSystem:
        return _unknown(args.system)
    except ContentError as exc:
        print(f"{PROG}: {exc.relative_to(lessons_root())}", file=sys.stderr)
        return 2
    with Progress(spec.id) as progress:
        der = derive(spec, cache=not args.no_cache, progress=progress)
    if args.format == "json":
        text = json.dumps(derivation_to_dict(der), indent=2, ensure_ascii=False) + "\n"
    elif args.format == "latex":
        text = format_latex(der)
    else:
        text = format_text(der)
    sys.stdout.write(text)
    return 0


def header_timeout_protocol(seconds: float) -> type:
    """uvicorn's h11 protocol with a deadline for a request's headers.

    uvicorn times out an idle connection only *after* a response (``timeout_keep_alive``):
    a client that connects and sends half a request line, or nothing, is never closed —
    1,500 such connections stayed open for 30 s and more. This protocol arms its own timer
    when the connection opens and cancels it once h11 has read the first request's complete
    headers (uvicorn's ``cycle`` exists then); a client that has not sent them within
    ``seconds`` is closed, whatever it trickles in meanwhile.
    """
    from uvicorn.protocols.http.h11_impl import H11Protocol

    class HeaderTimeoutH11(H11Protocol):
        def connection_made(self, transport) -> None:  # type: ignore[override]
            super().connection_made(transport)
            self._header_timer = self.loop.call_later(seconds, self.timeout_keep_alive_handler)

        def handle_events(self) -> None:
            super().handle_events()
            if self.cycle is not None and self._header_timer is not None:
                self._header_timer.cancel()  # the headers are in: keep-alive rules now
                self._header_timer = None

        def handle_websocket_upgrade(self, event) -> None:
            # the connection becomes a websocket's: the timer must never close it
            if self._header_timer is not None:
                self._header_timer.cancel()
                self._header_timer = None
            super().handle_websocket_upgrade(event)

        def connection_lost(self, exc) -> None:
            if self._header_timer is not None:
                self._header_timer.cancel()
                self._header_timer = None
            super().connection_lost(exc)

    return HeaderTimeoutH11


def server_config(app, settings, **overrides):
    """The ``uvicorn.Config`` of ``lagrangelab serve``: the limits against slow and
    greedy clients (``docs/security.md``).

    * headers within ``settings.header_timeout`` s (:func:`header_timeout_protocol`),
      an idle keep-alive connection closed after ``settings.keep_alive`` s;
    * at most ``settings.max_connections`` open connections (uvicorn's
      ``limit_concurrency``: past it, new requests get 503);
    * websocket messages of at most ``settings.ws_max_size`` bytes (``ws_max_size``), h11's
      buffer of an incomplete request head at 64 KB;
    * ``X-Forwarded-For`` is read by the app's own middleware from
      ``settings.forwarded_allow_ips`` only, so uvicorn's is off (and ``forwarded_allow_ips``
      is set explicitly all the same, never taken from uvicorn's environment variable).
    """
    import uvicorn

    options = {
        "host": settings.host,
        "port": settings.port,
        "http": header_timeout_protocol(settings.header_timeout),
        "timeout_keep_alive": max(1, round(settings.keep_alive)),
        "limit_concurrency": settings.max_connections,
        "ws_max_size": settings.ws_max_size,
        "h11_max_incomplete_event_size": 64 * 1024,
        "proxy_headers": False,
        "forwarded_allow_ips": settings.forwarded_allow_ips,
        **overrides,
    }
    return uvicorn.Config(app, **options)


def _cmd_serve(args: argparse.Namespace) -> int:
    import uvicorn  # only here: `derive` should not pay for the web stack

    from .api.access_log import configure_logging
    from .app import Settings, create_app

    base = Settings.from_env(warm_default=True)
    # every setting from the environment; the flags override host, port and warm-up
    settings = base.model_copy(
        update={
            "host": args.host or base.host,
            "port": args.port if args.port is not None else base.port,
            "warm": False if args.no_warm else base.warm,
            "reload_content": args.reload_content or base.reload_content,
        }
    )
    if args.workers is not None:
        return _serve_workers(args, settings)
    overrides: dict = {}
    tag = ""
    if settings.worker_id:  # one of `serve --workers`: its supervisor drains it with SIGTERM
        from .supervisor import WORKER_GRACE

        overrides["timeout_graceful_shutdown"] = WORKER_GRACE
        tag = f"[{settings.worker_id}] "
    configure_logging(settings.log_format, tag=tag)
    # JSON: uvicorn's loggers write through the root's handler, and the app writes the
    # access lines (with the request id); text: uvicorn's own lines, as always
    if settings.log_format == "json":
        overrides.update(log_config=None, access_log=False)
    uvicorn.Server(server_config(create_app(settings), settings, **overrides)).run()
    return 0


def _layout(args: argparse.Namespace, settings) -> WorkerLayout:
    return WorkerLayout.from_base(
        args.workers, port=settings.port, worker_port=args.worker_port, host=settings.host
    )


def _nginx_text(layout: WorkerLayout, runtime_dir: Path, settings, *, foreground: bool) -> str:
    from .api.guards import BROWSER_COOKIE
    from .app import BODY_LIMITS

    return nginx_config(
        layout,
        runtime_dir=runtime_dir,
        max_body=max([settings.max_body, *(n for _, n in BODY_LIMITS)]),
        browser_cookie=BROWSER_COOKIE,
        foreground=foreground,
    )


def _serve_workers(args: argparse.Namespace, settings) -> int:
    """``serve --workers N``: the supervisor of :mod:`lagrangelab.supervisor`."""
    from .api.access_log import configure_logging
    from .supervisor import (
        NginxMissing,
        Supervisor,
        default_runtime_dir,
        find_nginx,
        worker_command,
    )

    configure_logging(settings.log_format)
    try:
        layout = _layout(args, settings)
        nginx = None if args.no_nginx else find_nginx(args.nginx)
    except (ValueError, NginxMissing) as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    runtime = Path(args.runtime_dir) if args.runtime_dir else default_runtime_dir(layout.port)
    extra = [
        f
        for f, on in (("--no-warm", args.no_warm), ("--reload-content", args.reload_content))
        if on
    ]
    supervisor = Supervisor(
        layout,
        runtime_dir=runtime,
        config=_nginx_text(layout, runtime, settings, foreground=True),
        worker_argv=lambda name, port: worker_command(name, port, extra=extra),
        worker_env=lambda name: {**os.environ, "LAGRANGELAB_WORKER_ID": name},
        nginx=nginx,
    )
    try:
        status = supervisor.run()
    except RuntimeError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        status = 1
    # Nothing is left to clean up once the children have exited, and the interpreter's
    # teardown of what this process imported (the app, sympy) took 3 s of the drain's
    # 10 on a loaded machine: leave at once.
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)


def _cmd_nginx_config(args: argparse.Namespace) -> int:
    from .app import Settings
    from .supervisor import default_runtime_dir

    settings = Settings.from_env()
    settings = settings.model_copy(
        update={
            "host": args.host or settings.host,
            "port": args.port if args.port is not None else settings.port,
        }
    )
    try:
        layout = _layout(args, settings)
    except ValueError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    runtime = Path(args.runtime_dir) if args.runtime_dir else default_runtime_dir(layout.port)
    sys.stdout.write(_nginx_text(layout, runtime, settings, foreground=args.foreground))
    return 0


def _cmd_openapi(args: argparse.Namespace) -> int:
    from .app import Settings, create_app  # only here, as for `serve`

    # the defaults, not the environment: the schema is the code's, whatever the machine
    # (an in-memory database, so that nothing is created on disk)
    schema = create_app(Settings(database_url="sqlite://")).openapi()
    json.dump(schema, sys.stdout, indent=2, ensure_ascii=False)
    sys.stdout.write("\n")
    return 0


def _cmd_cache(args: argparse.Namespace) -> int:
    from .mechanics import cache

    reason = cache.refusal()
    if reason is not None:
        print(f"{PROG}: the cache is not used: {reason}", file=sys.stderr)
    if args.action == "clear":
        counts = cache.clear()
        n = counts.pop(cache.DERIVATIONS.name)
        others = sum(counts.values())
        print(
            f"removed {n} cached derivation{'s' if n != 1 else ''} and {others} other "
            f"entr{'ies' if others != 1 else 'y'} (compiled kernels, exports) "
            f"from {cache.cache_dir()}"
        )
    else:
        print(cache.cache_dir())
    return 0


def _cmd_lessons(args: argparse.Namespace) -> int:

    if args.path is not None and Path(args.path).is_dir():
        # the course's systems as the server finds them with LAGRANGELAB_LESSONS=PATH: its
        # own YAML files, not those of the repository's lessons/ folder
        before = os.environ.get("LAGRANGELAB_LESSONS")
        os.environ["LAGRANGELAB_LESSONS"] = str(Path(args.path).resolve())
        try:
            return _check_lessons(args.path)
        finally:  # (main() is also called in-process, by tests)
            if before is None:
                os.environ.pop("LAGRANGELAB_LESSONS", None)
            else:
                os.environ["LAGRANGELAB_LESSONS"] = before
    return _check_lessons(args.path)


def _check_lessons(path: str | None) -> int:
    from .content.course import Course

    course = Course(path)
    if not course.files() and not course.system_files():
        print(f"{PROG}: no lesson files (*.md) under {course.root}", file=sys.stderr)
        return 2
    total = len(course.files())
    seen = []
    # one stream, flushed line by line: each file's errors right under its progress line
    # (stdout and stderr interleave arbitrarily through a pipe or in CI logs)
    out = sys.stdout

    def say(line: str) -> None:
        out.write(line + "\n")
        out.flush()

    def progress(slug: str) -> None:  # lessons derive their systems: that can take a while
        kind, _, what = slug.partition(": ")
        if kind in ("system", "math") and what:  # a system file, or the KaTeX batch
            say(f"[{kind}] {what}")
            return
        seen.append(slug)
        say(f"[{len(seen)}/{total}] {slug}")

    count, errors = course.check(
        progress, warn=lambda w: say(f"warning: {w}"), on_error=lambda e: say(f"  {e}")
    )
    exercises = sum(len(s.exercise_ids) for s in course.sources_ok())
    status = "ok" if not errors else f"{len(errors)} error{'s' if len(errors) != 1 else ''}"
    say(f"{count} files, {exercises} exercises checked: {status}")
    return 1 if errors else 0


def _worker_options(parser: argparse.ArgumentParser, *, required: bool = False) -> None:
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        required=required,
        metavar="N",
        help="N worker processes behind nginx (docs/deploy.md); without it, one process",
    )
    parser.add_argument(
        "--worker-port",
        type=int,
        default=None,
        metavar="PORT",
        help="the first worker's port on 127.0.0.1, the others follow (default: --port + 1)",
    )
    parser.add_argument(
        "--runtime-dir",
        default=None,
        metavar="PATH",
        help="nginx's config, pid and temp files, the workers' pid files "
        "(default $XDG_RUNTIME_DIR/lagrangelab-PORT or /tmp/lagrangelab-UID-PORT)",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (subcommands ``serve``, ``derive``, ``cache``, ``lessons``,
    ``openapi``)."""
    parser = argparse.ArgumentParser(
        prog=PROG, description="Derive, simulate and teach the dynamics of mechanical systems."
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    serve = sub.add_parser("serve", help="run the web app (http://127.0.0.1:8000 by default)")
    serve.add_argument(
        "--host", default=None, help="interface to bind (default $LAGRANGELAB_HOST or 127.0.0.1)"
    )
    serve.add_argument(
        "--port", type=int, default=None, help="port (default $LAGRANGELAB_PORT or 8000)"
    )
    serve.add_argument(
        "--no-warm",
        action="store_true",
        help="do not derive the built-in systems in the background at startup",
    )
    serve.add_argument(
        "--reload-content",
        action="store_true",
        help="development mode: open pages reload when their lesson or system file is saved",
    )
    _worker_options(serve)
    serve.add_argument(
        "--no-nginx",
        action="store_true",
        help="with --workers: start the workers only (your own nginx runs `nginx-config`'s)",
    )
    serve.add_argument("--nginx", default=None, metavar="PATH", help="the nginx binary")
    serve.set_defaults(run=_cmd_serve)

    front = sub.add_parser(
        "nginx-config",
        help="print the nginx config of `serve --workers N` (for an nginx you run yourself)",
    )
    front.add_argument("--host", default=None, help="interface nginx listens on")
    front.add_argument("--port", type=int, default=None, help="port nginx listens on")
    _worker_options(front, required=True)
    front.add_argument(
        "--foreground",
        action="store_true",
        help="with `daemon off;` and the error log on stderr (as `serve --workers` runs it)",
    )
    front.set_defaults(run=_cmd_nginx_config)

    der = sub.add_parser(
        "derive",
        help="derive the equations of motion of a built-in or a course's YAML system",
        epilog="systems: " + ", ".join(module_ids()),
    )
    der.add_argument("system", metavar="SYSTEM", help="a system id, e.g. planar_elbow")
    der.add_argument(
        "--lessons",
        default=None,
        metavar="PATH",
        help="a course folder whose YAML systems to find too (default $LAGRANGELAB_LESSONS)",
    )
    der.add_argument(
        "--format",
        choices=("text", "latex", "json"),
        default="text",
        help="text: steps and results; latex: the steps' LaTeX; json: as the API",
    )
    der.add_argument(
        "--no-cache",
        action="store_true",
        help="derive from scratch instead of using the disk cache",
    )
    der.set_defaults(run=_cmd_derive)

    cache = sub.add_parser("cache", help="manage the disk cache (derivations, kernels, exports)")
    cache.add_argument(
        "action",
        choices=("clear", "path"),
        help="clear: delete every cached entry; path: print the folder",
    )
    cache.set_defaults(run=_cmd_cache)

    lessons = sub.add_parser("lessons", help="work with the course's lesson files")
    lessons.add_argument(
        "action",
        choices=("check",),
        help="check: validate lessons and systems and run every exercise's test answers",
    )
    lessons.add_argument(
        "path",
        nargs="?",
        default=None,
        metavar="PATH",
        help="a lesson file or folder (default $LAGRANGELAB_LESSONS or the built-in lessons/)",
    )
    lessons.set_defaults(run=_cmd_lessons)

    openapi = sub.add_parser("openapi", help="write the HTTP API's OpenAPI schema (JSON) on stdout")
    openapi.set_defaults(run=_cmd_openapi)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (``console_scripts`` exits with it)."""
    args = build_parser().parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())

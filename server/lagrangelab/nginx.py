"""The nginx configuration of ``lagrangelab serve --workers N`` (and ``nginx-config``).

nginx is the router in front of the worker processes; it needs no lookup, because a live
session's id names the worker that holds it (``w2-Xk…``: ``Settings.worker_id``, put in
front of the id by :class:`~lagrangelab.simulation.SessionManager`). One ``map`` on the
request's path picks the upstream:

* ``/api/sessions/w2-…`` (its REST calls and its state stream) and ``/viewer/w2-…`` (the 3D
  view, its websocket and its Frame button) → worker 2 alone: the session lives nowhere
  else, so there is nothing to retry; a dead owner answers 502 and the page rebuilds the
  session (``web/js/recovery.js``);
* every other ``/api/`` call, the creation of sessions among them → a consistent hash of
  the client (its address and its browser-id cookie): one client's sessions, checks and
  heavy computations land on one worker, so each worker's per-client limits are the
  client's limits, as with one process (least connections would let a client hold N times
  its quota). When that worker is down, nginx takes the next one;
* pages, scripts, styles and fonts → the worker with the fewest connections.

Besides: websocket upgrade headers (``map $http_upgrade $connection_upgrade``), long read
timeouts (a paused session's stream is silent), the app's body limit, gzip done by nginx
(the workers are asked for plain bodies: compression is CPU a GIL-bound worker need not
spend), ``X-Forwarded-For`` for the workers' per-client limits (they trust 127.0.0.1), and
a ``X-Lagrangelab-Worker`` response header naming the worker that answered.

>>> text = nginx_config(WorkerLayout(port=8000, worker_ports=(8001, 8002)), runtime_dir="/run/x")
>>> "server 127.0.0.1:8002" in text, "~^/(?:api/sessions|viewer)/w2-  lagrangelab_w2;" in text
(True, True)
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

__all__ = ["WorkerLayout", "nginx_config", "worker_name"]


def worker_name(k: int) -> str:
    """The id of the ``k``-th worker (1-based): ``w1``, ``w2``, … (``Settings.worker_id``)."""
    return f"w{k}"


@dataclass(frozen=True)
class WorkerLayout:
    """Where the front listens and where each worker does (127.0.0.1 only)."""

    port: int
    worker_ports: tuple[int, ...]
    host: str = "127.0.0.1"

    @classmethod
    def from_base(cls, workers: int, *, port: int, worker_port: int | None = None, host: str):
        """Workers on ``worker_port``, ``worker_port + 1``, … (default: ``port + 1``, …)."""
        if workers < 1:
            raise ValueError(f"--workers must be at least 1, not {workers}")
        base = port + 1 if worker_port is None else worker_port
        ports = tuple(range(base, base + workers))
        if port in ports:
            raise ValueError(f"the public port {port} is one of the workers' ({base}…)")
        if ports[-1] > 65535:
            raise ValueError(f"worker ports {base}…{ports[-1]}: past 65535")
        return cls(port=port, worker_ports=ports, host=host)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(worker_name(k) for k in range(1, len(self.worker_ports) + 1))


def _listen(host: str, port: int) -> str:
    if ":" in host:  # IPv6
        return f"[{host}]:{port}"
    return f"{host}:{port}"


def nginx_config(
    layout: WorkerLayout,
    *,
    runtime_dir: str | os.PathLike,
    max_body: int = 65536,
    browser_cookie: str = "lagrangelab_bid",
    foreground: bool = True,
) -> str:
    """The whole ``nginx.conf`` (see the module doc). Its pid file, temp folders and logs
    are in ``runtime_dir``; ``foreground``: ``daemon off;`` (the supervisor's child)."""
    rt = Path(runtime_dir)
    names = layout.names
    ups = list(zip(names, layout.worker_ports, strict=True))
    servers = "\n".join(
        f"        server 127.0.0.1:{p} max_fails=1 fail_timeout=2s;" for _, p in ups
    )
    owners = "\n".join(f"        ~^/(?:api/sessions|viewer)/{n}-  lagrangelab_{n};" for n, _ in ups)
    singles = "\n".join(f"    upstream lagrangelab_{n} {{ server 127.0.0.1:{p}; }}" for n, p in ups)
    # the last address is the one that answered (a retried request lists every one tried)
    answered = "\n".join(f"        ~(^|\\s)127\\.0\\.0\\.1:{p}$  {n};" for n, p in ups)
    temp = "\n".join(
        f"    {kind}_temp_path {rt / 'nginx-temp' / kind};"
        for kind in ("client_body", "proxy", "fastcgi", "uwsgi", "scgi")
    )
    return f"""# Lagrange Lab: nginx in front of {len(names)} worker processes
# (written by `lagrangelab serve --workers` / `lagrangelab nginx-config`; see
# docs/deploy.md). A session's id names its worker: /api/sessions/w1-… → worker w1.
{"daemon off;" if foreground else "# daemon on (run by your own service manager)"}
worker_processes 1;
pid {rt / "nginx.pid"};
error_log {"stderr" if foreground else rt / "nginx-error.log"} warn;
# SIGQUIT (the supervisor's drain): open websockets get this long to close
worker_shutdown_timeout 5s;

events {{
    worker_connections 4096;
}}

http {{
    access_log off;
{temp}
    server_tokens off;

    # the app's own body limit (Settings.max_body): larger bodies never reach a worker
    client_max_body_size {max_body};

    # compression here, not in the (GIL-bound) workers: they are asked for plain bodies
    gzip on;
    gzip_proxied any;
    gzip_min_length 2048;
    gzip_comp_level 5;
    gzip_vary on;
    gzip_types application/json application/javascript text/javascript text/css
               image/svg+xml text/plain;

    map $http_upgrade $connection_upgrade {{
        default upgrade;
        ""      close;
    }}

    # the session id names its owner; other API calls follow the client; the rest is
    # balanced (first match wins)
    map $uri $lagrangelab_upstream {{
{owners}
        ~^/api/  lagrangelab_clients;
        default  lagrangelab_any;
    }}

    # which worker answered
    map $upstream_addr $lagrangelab_worker {{
{answered}
        default  "";
    }}

{singles}

    upstream lagrangelab_clients {{
        hash "$remote_addr $cookie_{browser_cookie}" consistent;
{servers}
    }}

    upstream lagrangelab_any {{
        least_conn;
{servers}
    }}

    server {{
        listen {_listen(layout.host, layout.port)};
        server_name _;

        proxy_http_version 1.1;
        proxy_set_header Host $http_host;
        proxy_set_header X-Forwarded-For $proxy_add_x_forwarded_for;
        proxy_set_header X-Forwarded-Proto $scheme;
        proxy_set_header Upgrade $http_upgrade;
        proxy_set_header Connection $connection_upgrade;
        proxy_set_header Accept-Encoding "";

        proxy_connect_timeout 2s;
        # a paused session's stream and an idle 3D view are silent for long stretches
        proxy_read_timeout 3600s;
        proxy_send_timeout 3600s;
        # a worker that refuses the connection (dead, restarting): the next one, where
        # there is one (a session's owner has none)
        proxy_next_upstream error timeout;
        proxy_next_upstream_tries 0;

        add_header X-Lagrangelab-Worker $lagrangelab_worker always;

        location / {{
            proxy_pass http://$lagrangelab_upstream;
        }}

        # the reload events of `--reload-content` (server-sent): passed on as they come
        location = /api/content-events {{
            proxy_pass http://$lagrangelab_upstream;
            proxy_buffering off;
        }}
    }}
}}
"""

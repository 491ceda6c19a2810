"""How the app runs: one :class:`Settings` class, read from ``LAGRANGELAB_*`` variables.

Every setting is a typed field with its default and its allowed range; the environment
variable of a field is ``LAGRANGELAB_`` and its name in capitals (``max_body`` →
``LAGRANGELAB_MAX_BODY``) unless the field names another (``web_dir`` → ``LAGRANGELAB_WEB``).
Four variables are rates written ``count/seconds`` and fill two fields each
(``LAGRANGELAB_CHECK_RATE=10/10`` → ``check_limit``, ``check_window``).

* ``Settings(...)`` takes exactly what it is given (tests, notebooks): no variable is read;
* :meth:`Settings.from_env` reads the process environment and a ``.env`` file in the
  working folder (the environment wins over the file), or a mapping given to it.

A value outside its range, or not of its type, is a :class:`SettingsError` that names the
variable and what it allows — the server does not start on a typo.

The README's table of the variables is :func:`settings_table` (a test keeps them equal).

>>> s = Settings.from_env({"LAGRANGELAB_PORT": "9000", "LAGRANGELAB_CHECK_RATE": "5/60"})
>>> s.port, s.check_limit, s.check_window
(9000, 5, 60.0)
>>> try:
...     Settings.from_env({"LAGRANGELAB_PORT": "80000"})
... except SettingsError as exc:
...     print(exc)
LAGRANGELAB_PORT='80000': must be in [0, 65535] (Input should be less than or equal to 65535)
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal, get_args

from annotated_types import Ge, Gt, Le, Lt
from pydantic import Field, ValidationError, field_validator, model_validator
from pydantic.fields import FieldInfo
from pydantic_settings import (
    BaseSettings,
    DotEnvSettingsSource,
    EnvSettingsSource,
    NoDecode,
    PydanticBaseSettingsSource,
    SettingsConfigDict,
)

__all__ = [
    "DEFAULT_NODE_MODULES",
    "DEFAULT_WEB_DIR",
    "ENV_PREFIX",
    "RATES",
    "Settings",
    "SettingsError",
    "settings_table",
]

ENV_PREFIX = "LAGRANGELAB_"

DEFAULT_WEB_DIR = Path(__file__).resolve().parents[2] / "web"
"""``web/`` at the top of the repository (``server/lagrangelab/`` → ``../../web``)."""

DEFAULT_NODE_MODULES = Path(__file__).resolve().parents[2] / "node_modules"
"""``node_modules/`` next to ``package.json`` at the top of the repository."""

RATES: dict[str, tuple[str, str, float | None, str]] = {
    "LAGRANGELAB_CHECK_RATE": ("check_limit", "check_window", 10.0, "answer checks per client"),
    "LAGRANGELAB_TOKEN_FAILURES": (
        "token_failures",
        "token_window",
        None,
        "wrong instructor tokens per address (then 429)",
    ),
    "LAGRANGELAB_SESSION_RATE": (
        "session_limit",
        "session_window",
        None,
        "live sessions one client may create",
    ),
    "LAGRANGELAB_HEAVY_RATE": ("heavy_limit", "heavy_window", None, "heavy requests per client"),
}
"""``count/seconds`` variables → (count field, seconds field, seconds when the text leaves
them out (None: it may not), what is counted)."""

_NOT_FROM_ENV = {"env": None}
"""``json_schema_extra`` of a field no variable sets (``LAGRANGELAB_CACHE`` names the cache
folder of :mod:`.mechanics.cache`, not the ``cache`` switch)."""


def _env(name: str) -> dict[str, Any]:
    """``Field`` arguments of a field read from ``LAGRANGELAB_{name}``."""
    return {"validation_alias": ENV_PREFIX + name}


class SettingsError(ValueError):
    """Settings that cannot be used; the message names each variable and what it allows."""


class Settings(BaseSettings):
    """How the app runs. Immutable; build one directly or with :meth:`from_env`.

    ``warm`` gets every lesson and system ready in the background at startup, in course
    order (lesson 1 first), yielding to requests, with what the disk cache misses derived
    by a child process at low priority (``api/services/warmup.py``), so a class opening
    its lessons together does not wait; ``cache`` uses the disk cache of derivations (off
    only for benchmarks and tests of the engine itself).
    """

    model_config = SettingsConfigDict(
        env_prefix=ENV_PREFIX,
        env_file=".env",
        env_ignore_empty=True,  # LAGRANGELAB_X= (empty) means unset, as before
        extra="ignore",
        frozen=True,
        populate_by_name=True,  # Settings(web_dir=…) by name, LAGRANGELAB_WEB from outside
        validate_default=True,
    )

    host: str = Field("127.0.0.1", description="interface `lagrangelab serve` binds to")
    port: int = Field(8000, ge=0, le=65535, description="its port")
    warm: bool = Field(False, description="derive every built-in system at startup (serve: on)")
    web_dir: Path = Field(DEFAULT_WEB_DIR, description="folder of the static pages", **_env("WEB"))
    node_modules: Path = Field(
        DEFAULT_NODE_MODULES,
        description="`node_modules` of the pages' npm packages (KaTeX, uPlot, MathLive)",
        **_env("NODE"),
    )
    cache: bool = Field(
        True,
        description="use the disk cache of derivations (`LAGRANGELAB_CACHE` is its folder)",
        json_schema_extra=_NOT_FROM_ENV,
    )
    session_expiry: float = Field(
        60.0,
        gt=0,
        description="seconds a live session survives with no viewer, no stream and no API call",
        **_env("EXPIRY"),
    )
    viewer: bool = Field(True, description="run the 3D viewer (viser, on 127.0.0.1 only)")
    viewer_port: int = Field(
        0,
        ge=0,
        le=65535,
        description="the viewer's internal port (0: any free port)",
        json_schema_extra=_NOT_FROM_ENV,
    )
    check_workers: int = Field(2, ge=1, le=64, description="sandboxed answer-checker processes")
    check_timeout: float = Field(
        3.0,
        gt=0,
        le=600,
        description="seconds of wall time one check may take (then its worker is replaced)",
    )
    check_memory_mb: int = Field(
        512,
        ge=16,
        description="address space of a checker process, MB (`RLIMIT_AS`)",
        json_schema_extra=_NOT_FROM_ENV,
    )
    check_limit: int = Field(10, ge=1, description="checks per client in `check_window` s")
    check_window: float = Field(10.0, gt=0, description="seconds of `check_limit`")
    database_url: str | None = Field(
        None,
        repr=False,  # it may hold a password
        description="the database every worker shares: `postgresql://user:pw@host/db` "
        "(psycopg 3) or `sqlite:///path` (unset: a SQLite file of this user)",
    )
    attempts_url: str | None = Field(
        None,
        repr=False,
        description="deprecated: the old name of `LAGRANGELAB_DATABASE_URL`",
    )
    instructor_token: str | None = Field(
        None, repr=False, description="token of `/instructor` (unset: the view answers 401)"
    )
    check_cost: float = Field(
        0.25,
        ge=0.001,
        le=60.0,
        description="worker seconds one token of the check rate pays for (a 3 s check: 12)",
    )
    attempts_per_day: int = Field(
        200, ge=1, le=10**6, description="stored attempts per client and exercise in 24 h"
    )
    token_failures: int = Field(10, ge=1, description="wrong instructor tokens per address …")
    token_window: float = Field(60.0, gt=0, description="… in this many seconds (then 429)")
    max_body: int = Field(
        65536, ge=1024, le=2**30, description="bytes of a request body (413 above)"
    )
    ws_max_size: int = Field(
        262144, ge=1024, le=2**30, description="bytes of one websocket message from a browser"
    )
    public_origins: Annotated[tuple[str, ...], NoDecode] = Field(
        (),
        description="origins besides the request's `Host` allowed to open the websockets "
        "(comma-separated)",
    )
    forwarded_allow_ips: str = Field(
        "127.0.0.1", description="proxies whose `X-Forwarded-For` names the client"
    )
    sessions_per_client: int = Field(4, ge=1, le=10_000, description="live sessions per browser")
    sessions_per_address: int = Field(
        100, ge=1, le=100_000, description="live sessions per address"
    )
    session_limit: int = Field(10, ge=1, description="sessions one client may create …")
    session_window: float = Field(60.0, gt=0, description="… per this many seconds")
    heavy_workers: int = Field(2, ge=1, le=64, description="heavy computations at once")
    heavy_queue: int = Field(4, ge=0, le=1000, description="more that may wait (then 503)")
    heavy_limit: int = Field(20, ge=1, description="heavy requests one client may send …")
    heavy_window: float = Field(60.0, gt=0, description="… per this many seconds")
    max_work: int = Field(
        360_000,
        ge=1,
        le=10**9,
        description="steps × degrees of freedom of one `/simulate` (PUMA 560: 60 s at 1 ms)",
    )
    header_timeout: float = Field(
        10.0, ge=0.1, le=3600, description="seconds a client has to send its headers"
    )
    keep_alive: float = Field(
        5.0, ge=0.1, le=3600, description="seconds an idle connection stays open"
    )
    max_connections: int = Field(
        1000, ge=1, le=10**6, description="open connections at most (then 503)"
    )
    reload_content: bool = Field(
        False, description="development: open pages reload when their lesson file is saved"
    )
    log_format: Literal["text", "json"] = Field(
        "text", description="`json`: one JSON object per log line (time, level, logger, message)"
    )

    worker_id: str | None = Field(
        None,
        pattern=r"^w[1-9][0-9]{0,2}$",
        description="this process's name among `serve --workers` (set by the supervisor: "
        "`w1`, `w2`, …); it prefixes the ids of the sessions it holds",
    )

    @model_validator(mode="after")
    def _one_database(self) -> Settings:
        if self.database_url and self.attempts_url and self.database_url != self.attempts_url:
            raise ValueError(
                "LAGRANGELAB_DATABASE_URL and LAGRANGELAB_ATTEMPTS_URL (its deprecated old "
                "name) name different databases: set only LAGRANGELAB_DATABASE_URL"
            )
        return self

    @property
    def database(self) -> str | None:
        """The database's URL: ``database_url``, else the deprecated ``attempts_url``
        (None: :func:`lagrangelab.database.default_database_url`)."""
        return self.database_url or self.attempts_url

    @field_validator("web_dir", "node_modules", mode="after")
    @classmethod
    def _absolute(cls, path: Path) -> Path:
        return path.expanduser().resolve()

    @field_validator("public_origins", mode="before")
    @classmethod
    def _comma_separated(cls, value: Any) -> Any:
        if isinstance(value, str):
            return tuple(o.strip() for o in value.split(",") if o.strip())
        return value

    @classmethod
    def settings_customise_sources(
        cls,
        settings_cls: type[BaseSettings],
        init_settings: PydanticBaseSettingsSource,
        env_settings: PydanticBaseSettingsSource,
        dotenv_settings: PydanticBaseSettingsSource,
        file_secret_settings: PydanticBaseSettingsSource,
    ) -> tuple[PydanticBaseSettingsSource, ...]:
        """``Settings(...)`` reads no variable: a test or a notebook gets what it asks for,
        whatever the shell exports; :meth:`from_env` adds the environment."""
        return (init_settings,)

    @classmethod
    def from_env(
        cls,
        env: Mapping[str, str] | None = None,
        *,
        warm_default: bool = False,
        env_file: Path | str | None = ".env",
    ) -> Settings:
        """Settings from ``LAGRANGELAB_*`` variables: ``env``, or the process environment
        and then ``env_file`` (ignored when absent; not read when ``env`` is given).

        ``warm_default`` is ``warm`` when ``LAGRANGELAB_WARM`` is unset (``serve``: on).

        >>> s = Settings.from_env({"LAGRANGELAB_PORT": "9000", "LAGRANGELAB_WARM": "1"})
        >>> s.host, s.port, s.warm
        ('127.0.0.1', 9000, True)
        """
        sources: list[EnvSettingsSource] = []
        if env is None and env_file is not None and Path(env_file).is_file():
            sources.append(_FromDotEnv(cls, env_file=env_file))
        sources.append(_FromMapping(cls, os.environ if env is None else env))
        values: dict[str, Any] = {}
        raw: dict[str, str | None] = {}
        for source in sources:  # later sources win
            values.update(source())
            raw.update(source.env_vars)
        by_field = {_variable(n, f): n for n, f in cls.model_fields.items() if _variable(n, f)}
        values = {by_field.get(k, k): v for k, v in values.items()}
        values.update(_rates(raw))
        values.setdefault("warm", warm_default)
        try:
            return cls(**values)
        except ValidationError as exc:
            raise SettingsError(_explain(cls, exc, values, raw)) from None


# --- reading variables ---------------------------------------------------------------------
def _variable(name: str, info: FieldInfo) -> str | None:
    """The variable of a field (None: no variable sets it)."""
    extra = info.json_schema_extra
    if isinstance(extra, dict) and "env" in extra and extra["env"] is None:
        return None
    alias = info.validation_alias
    return alias if isinstance(alias, str) else ENV_PREFIX + name.upper()


class _OnlyDeclared(EnvSettingsSource):
    """A field's value from its own variable only (none for the fields that have none)."""

    def get_field_value(self, field: FieldInfo, field_name: str) -> tuple[Any, str, bool]:
        if _variable(field_name, field) is None:
            return None, field_name, False
        return super().get_field_value(field, field_name)


class _FromMapping(_OnlyDeclared):
    """The ``LAGRANGELAB_*`` variables of a mapping (the process environment, or a test's)."""

    def __init__(self, settings_cls: type[BaseSettings], env: Mapping[str, str]):
        self._mapping = env
        super().__init__(settings_cls)

    def _load_env_vars(self) -> Mapping[str, str | None]:
        # case-insensitive like os.environ on Windows; an empty value means unset
        return {k.lower(): v for k, v in self._mapping.items() if v is not None and v.strip()}


class _FromDotEnv(_OnlyDeclared, DotEnvSettingsSource):
    """The variables of a ``.env`` file (``KEY=value`` lines)."""


def _rates(raw: Mapping[str, str | None]) -> dict[str, str]:
    """The fields of the ``count/seconds`` variables present in ``raw`` (lower-case keys)."""
    out: dict[str, str] = {}
    for var, (count_field, seconds_field, seconds_default, _) in RATES.items():
        text = raw.get(var.lower())
        if text is None:
            continue
        count, _, seconds = text.partition("/")
        if not seconds.strip() and seconds_default is not None:
            seconds = str(seconds_default)
        if not count.strip() or not seconds.strip():
            example = "/".join(
                _fmt(Settings.model_fields[f].default) for f in (count_field, seconds_field)
            )
            raise SettingsError(f"{var}={text!r}: expected count/seconds, like {example}")
        out[count_field], out[seconds_field] = count.strip(), seconds.strip()
    return out


def _fmt(x: Any) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def _range(info: FieldInfo) -> str:
    """What a field allows, from its type and bounds: ``[1024, 1073741824]``, ``> 0``, …"""
    low = high = None
    low_open = high_open = False
    for m in info.metadata:
        if isinstance(m, Ge):
            low = m.ge
        elif isinstance(m, Gt):
            low, low_open = m.gt, True
        elif isinstance(m, Le):
            high = m.le
        elif isinstance(m, Lt):
            high, high_open = m.lt, True
    kind = info.annotation
    if getattr(kind, "__origin__", None) is Literal:
        return " / ".join(f"`{v}`" for v in get_args(kind))
    if kind is Path:
        return "a folder"
    if kind is bool:
        return "1, true, yes, on / 0, false, no, off"
    word = "a whole number" if kind is int else "a number" if kind is float else ""
    if low is not None and high is not None:
        return f"{'(' if low_open else '['}{_fmt(low)}, {_fmt(high)}{')' if high_open else ']'}"
    if low is not None:
        return f"{word} {'>' if low_open else '≥'} {_fmt(low)}".strip()
    if high is not None:
        return f"{word} {'<' if high_open else '≤'} {_fmt(high)}".strip()
    return word or "text"


def _explain(
    cls: type[Settings],
    exc: ValidationError,
    values: Mapping[str, Any],
    raw: Mapping[str, str | None],
) -> str:
    """One line per bad value: its variable (or field), the value, what it allows, why."""
    lines = []
    rate_of = {f: var for var, fs in RATES.items() for f in fs[:2]}
    for err in exc.errors():
        name = str(err["loc"][0]) if err["loc"] else ""
        info = cls.model_fields.get(name)
        if info is None:
            lines.append(err["msg"].removeprefix("Value error, "))
            continue
        var = rate_of.get(name) or _variable(name, info) or name
        text = raw.get(var.lower(), values.get(name)) if name in rate_of else values.get(name)
        part = (
            f" (its {'count' if name == RATES[var][0] else 'seconds'})" if name in rate_of else ""
        )
        allowed = _range(info)
        allowed = f"in {allowed}" if allowed[0] in "[(" else allowed
        allowed = f"one of {allowed}" if info.annotation is bool else allowed
        lines.append(f"{var}={text!r}{part}: must be {allowed} ({err['msg']})")
    return "; ".join(lines)


# --- the README's table ----------------------------------------------------------------------
def settings_table() -> str:
    """The Markdown table of every variable: name, default, what it allows, meaning.

    >>> settings_table().splitlines()[2].split(" | ")[0]
    '| `LAGRANGELAB_HOST`'
    """
    rows = ["| variable | default | allowed | meaning |", "| --- | --- | --- | --- |"]
    rate_fields = {f: var for var, fs in RATES.items() for f in fs[:2]}
    done: set[str] = set()
    for name, info in Settings.model_fields.items():
        var = rate_fields.get(name) or _variable(name, info)
        if var is None or var in done:
            continue
        done.add(var)
        if var in RATES:
            count, seconds, _, what = RATES[var]
            ci, si = Settings.model_fields[count], Settings.model_fields[seconds]
            default = f"`{_fmt(ci.default)}/{_fmt(si.default)}`"
            allowed = f"count {_range(ci)} / seconds {_range(si)}"
            meaning = f"{what} / seconds (`{count}`, `{seconds}`)"
        else:
            default = _default_text(name, info)
            allowed = _range(info)
            meaning = info.description or ""
        rows.append(f"| `{var}` | {default} | {allowed} | {meaning} |")
    return "\n".join(rows)


def _default_text(name: str, info: FieldInfo) -> str:
    value = info.default
    if name == "web_dir":
        return "the repository's `web/`"
    if name == "node_modules":
        return "the repository's `node_modules/`"
    if value is None or value == ():
        return "unset"
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, float) and math.isfinite(value):
        return f"`{_fmt(value)}`"
    return f"`{value}`"

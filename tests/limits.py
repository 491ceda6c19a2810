"""Settings for a test app whose clients are one machine: every per-client limit and quota
of ``docs/security.md`` out of the way (the security tests are the ones that exercise
them). One check in flight per client still holds."""

from __future__ import annotations

NO_CLIENT_LIMITS = dict(
    check_limit=10_000,
    sessions_per_client=10_000,
    sessions_per_address=10_000,
    session_limit=10_000,
    heavy_limit=10_000,
    heavy_queue=100,
)

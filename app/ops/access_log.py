"""One JSON line per request on the `planner.access` logger, and the request id.

The line holds the request id, method, route template (never the raw path or query, which
could carry ids of other tenants or, by mistake, a secret), status, duration and tenant name.
Headers are never logged, so neither is `Authorization`. The request id is the client's
`X-Request-ID` when it is sane (1-128 of `A-Za-z0-9._-`), else a new one; it is returned in
`X-Request-ID` so a client can quote it.
"""

from __future__ import annotations

import json
import logging
import re
import time
import uuid
from datetime import UTC, datetime

from starlette.datastructures import MutableHeaders
from starlette.types import ASGIApp, Message, Receive, Scope, Send

logger = logging.getLogger("planner.access")

REQUEST_ID = re.compile(r"^[A-Za-z0-9._-]{1,128}$")


def request_id_of(scope: Scope) -> str:
    for name, value in scope.get("headers", []):
        if name == b"x-request-id":
            candidate: str = value.decode("latin-1")
            if REQUEST_ID.match(candidate):
                return candidate
            break
    return uuid.uuid4().hex


class JsonLineFormatter(logging.Formatter):
    """Access records are already JSON; anything else on the handler is wrapped as JSON."""

    def format(self, record: logging.LogRecord) -> str:
        if record.name == logger.name:
            return record.getMessage()
        return json.dumps(
            {
                "ts": datetime.fromtimestamp(record.created, UTC).isoformat(),
                "level": record.levelname.lower(),
                "logger": record.name,
                "message": record.getMessage(),
            }
        )


def configure_logging() -> None:
    """Send access lines to stderr once per process (tests add their own capture)."""
    if not any(getattr(h, "_planner", False) for h in logger.handlers):
        handler = logging.StreamHandler()
        handler.setFormatter(JsonLineFormatter())
        handler._planner = True  # type: ignore[attr-defined]
        logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    logger.propagate = True


class AccessLog:
    def __init__(self, app: ASGIApp, enabled: bool = True) -> None:
        self.app = app
        self.enabled = enabled

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        request_id = request_id_of(scope)
        scope.setdefault("state", {})["request_id"] = request_id
        started = time.perf_counter()
        status = 500

        async def send_with_id(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = message["status"]
                MutableHeaders(scope=message)["X-Request-ID"] = request_id
            await send(message)

        try:
            await self.app(scope, receive, send_with_id)
        finally:
            if self.enabled:
                route = scope.get("route")
                state = scope.get("state") or {}
                logger.info(
                    json.dumps(
                        {
                            "ts": datetime.now(UTC).isoformat(),
                            "request_id": request_id,
                            "method": scope["method"],
                            "route": getattr(route, "path", None) or "unmatched",
                            "status": status,
                            "duration_ms": round((time.perf_counter() - started) * 1000, 2),
                            "tenant": state.get("tenant"),
                        }
                    )
                )

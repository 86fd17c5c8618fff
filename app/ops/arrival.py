"""When each request arrived, for the budgets that count from it.

A path's or plan's time budget runs from the moment its request reaches the service, so time
spent queueing (for a worker thread, the city's index or a planning slot) counts against it.
This is the outermost middleware: it stamps `scope["state"]["arrived_s"]` (time.monotonic, the
clock every budget is read on) before anything else runs.
"""

from __future__ import annotations

import time

from starlette.types import ASGIApp, Receive, Scope, Send

ARRIVED_KEY = "arrived_s"


class RequestArrival:
    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http":
            scope.setdefault("state", {})[ARRIVED_KEY] = time.monotonic()
        await self.app(scope, receive, send)

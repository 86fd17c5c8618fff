"""Request body limits and the NUL guard, enforced before any endpoint runs.

The declared Content-Length is checked first (an oversized request is refused without reading
a byte of it); a body without one (chunked) is read up to the limit and refused the moment it
goes past. Uploads (building and station collections) and every other request have separate
limits. The accepted body is buffered and replayed to the app: every endpoint reads its body
whole anyway, so this costs no extra memory beyond one copy of an accepted body.

NUL characters are refused anywhere in a request (path, query, JSON body) with 422
`invalid_characters`: PostgreSQL text cannot hold them (the statement would fail with a 500),
SQLite would store them silently, and no field of this API needs one. In JSON a NUL can only
appear escaped, as `\u0000` preceded by an even number of backslashes.
"""

from __future__ import annotations

import re

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.errors import InvalidCharacters, PayloadTooLarge, problem_response
from app.settings import Settings

UPLOAD_PATH = re.compile(r"^/v1/cities/[^/]+/(buildings|charging-stations)/?$")


class BodyLimit:
    def __init__(self, app: ASGIApp, settings: Settings) -> None:
        self.app = app
        self.settings = settings

    def limit_for(self, scope: Scope) -> int:
        if scope["method"] == "PUT" and UPLOAD_PATH.match(scope["path"]):
            return self.settings.max_upload_bytes
        return self.settings.max_request_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        if "\x00" in scope["path"] or b"%00" in scope.get("query_string", b""):
            await _refuse_nul(scope, receive, send)
            return
        if scope["method"] in ("GET", "HEAD", "OPTIONS", "DELETE"):
            await self.app(scope, receive, send)
            return
        limit = self.limit_for(scope)
        declared = _content_length(scope)
        if declared is not None and declared > limit:
            await self._refuse(scope, receive, send, limit)
            return
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > limit:
                await self._refuse(scope, receive, send, limit)
                return
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        if JSON_NUL.search(body) or b"\x00" in body:
            await _refuse_nul(scope, receive, send)
            return
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    async def _refuse(self, scope: Scope, receive: Receive, send: Send, limit: int) -> None:
        error = PayloadTooLarge(f"the body is larger than this endpoint's limit of {limit} bytes")
        response = problem_response(error.problem(), {"Connection": "close"})
        await response(scope, receive, send)


JSON_NUL = re.compile(rb"(?<!\\)(?:\\\\)*\\u0000")


async def _refuse_nul(scope: Scope, receive: Receive, send: Send) -> None:
    error = InvalidCharacters("NUL characters are not accepted anywhere in a request")
    await problem_response(error.problem())(scope, receive, send)


def _content_length(scope: Scope) -> int | None:
    for name, value in scope.get("headers", []):
        if name == b"content-length":
            try:
                return int(value)
            except ValueError:
                return None
    return None

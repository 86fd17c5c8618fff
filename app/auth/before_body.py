"""The key of a request with a body is checked before a byte of the body is read.

FastAPI resolves the authentication dependency only once the body has been read and parsed,
so without this a client with no key could make the server take in 64 MiB per connection
before it answers 401. This middleware authenticates every request that declares a body
(Content-Length above 0, or Transfer-Encoding, on a method whose body is read) from its headers
alone; a missing or bad key is answered at once with `Connection: close`, so the server reads
nothing more from that connection than uvicorn's flow-control window (64 KiB) already
buffered. A good key's principal is kept on the request state, and the endpoint's dependency
uses it instead of looking the key up again. (A good key whose role may not call the endpoint
still has its body read, to disk, before the 403: the route is not known here.)
"""

from __future__ import annotations

from starlette.concurrency import run_in_threadpool
from starlette.datastructures import Headers
from starlette.types import ASGIApp, Receive, Scope, Send

from app.auth.service import Principal, principal_of_header
from app.errors import ProblemError, problem_response
from app.ops.body_limit import BODYLESS_METHODS
from app.resources import Resources

PRINCIPAL_STATE_KEY = "principal"


def declares_body(scope: Scope, headers: Headers) -> bool:
    """A request whose body BodyLimit would read: a method that carries one (not GET, HEAD,
    OPTIONS or DELETE, whose bodies nothing reads) with a Content-Length above 0 or chunked."""
    if scope["method"] in BODYLESS_METHODS:
        return False
    length = headers.get("content-length")
    return "transfer-encoding" in headers or (length is not None and length.strip() != "0")


class AuthenticateBeforeBody:
    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or not declares_body(scope, headers := Headers(scope=scope)):
            await self.app(scope, receive, send)
            return
        resources: Resources = scope["app"].state.resources
        try:
            principal = await run_in_threadpool(
                _authenticate, resources, headers.get("authorization")
            )
        except ProblemError as error:
            headers_out = {**(error.headers or {}), "Connection": "close"}
            await problem_response(error.problem(), headers_out)(scope, receive, send)
            return
        scope.setdefault("state", {})[PRINCIPAL_STATE_KEY] = principal
        await self.app(scope, receive, send)


def _authenticate(resources: Resources, header: str | None) -> Principal:
    resources.require_migrated()
    with resources.sessionmaker() as session:
        return principal_of_header(header, session)

"""Issue 10.3: BodyLimit spools an upload to a temporary file as it arrives (in memory only up
to 1 MiB) and finds escaped NULs across the chunks a body arrives in."""

from __future__ import annotations

import tracemalloc
from collections.abc import Iterator
from typing import Any

import anyio
from fastapi import Request
from hypothesis import given
from hypothesis import strategies as st

from app.ops.body_limit import JSON_NUL, BodyLimit, NulScanner, upload_file
from app.settings import Settings


def test_an_upload_is_spooled_to_disk_while_it_arrives() -> None:
    """32 MiB arriving in 64 KiB chunks: the middleware holds about its 1 MiB spool in
    memory, not the body (the old one buffered all of it)."""
    chunk, count = b" " * 65536, 512
    seen: list[int] = []

    async def endpoint(scope: Any, _receive: Any, send: Any) -> None:
        upload = upload_file(Request(scope))
        upload.file.seek(0, 2)
        seen.append(upload.file.tell())
        await send({"type": "http.response.start", "status": 204, "headers": []})
        await send({"type": "http.response.body", "body": b""})

    middleware = BodyLimit(endpoint, Settings())
    scope = {"type": "http", "method": "PUT", "path": "/v1/cities/x/buildings", "headers": []}
    messages: Iterator[dict[str, Any]] = iter(
        [{"type": "http.request", "body": chunk, "more_body": i < count - 1} for i in range(count)]
    )

    async def receive() -> dict[str, Any]:
        return next(messages)

    async def send(_message: dict[str, Any]) -> None:
        return None

    tracemalloc.start()
    try:
        anyio.run(middleware, scope, receive, send)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert seen == [len(chunk) * count]
    assert peak < 4 * 1024 * 1024, peak


@given(
    st.lists(st.sampled_from([b"\\", b"u", b"0", b"a", b"\\u0000", b'"']), max_size=40),
    st.lists(st.integers(1, 7), min_size=1, max_size=40),
)
def test_the_nul_scanner_sees_escapes_across_chunks(parts: list[bytes], cuts: list[int]) -> None:
    body = b"".join(parts)
    scanner, found, start = NulScanner(), False, 0
    for size in cuts * (len(body) + 1):
        if start >= len(body):
            break
        found = found or scanner.feed(body[start : start + size])
        start += size
    assert found == bool(JSON_NUL.search(body))

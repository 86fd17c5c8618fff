"""Issue 10.3: a request's key is checked before its body is read (uploads are spooled to disk
while they arrive: tests/app/ops/test_body_limit.py). Four connections without a key each
announcing 64 MiB used to take the server from 233 MB to 787 MB before it answered 401."""

from __future__ import annotations

import contextlib
import socket
import threading
from typing import Any

import anyio
import pytest
from fastapi.testclient import TestClient

from tests.app.faults import Server
from tests.app.helpers import assert_problem

BODY_BYTES = 64 * 1024 * 1024
CONNECTIONS = 4


def _vm_peak_kib(pid: int) -> int:
    """The process's peak resident set (VmHWM), KiB."""
    with open(f"/proc/{pid}/status") as status:
        for line in status:
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    raise AssertionError("no VmHWM")


def _headers(port: int, authorization: str | None) -> bytes:
    lines = [
        "PUT /v1/cities/some-city/buildings HTTP/1.1",
        f"Host: 127.0.0.1:{port}",
        "Content-Type: application/geo+json",
        f"Content-Length: {BODY_BYTES}",
    ]
    if authorization is not None:
        lines.append(f"Authorization: {authorization}")
    return ("\r\n".join(lines) + "\r\n\r\n").encode()


def _status_before_body(port: int, authorization: str | None) -> bytes:
    """Send only the headers of a 64 MiB upload and read the answer: it must come without the
    server having read any of the body."""
    with socket.create_connection(("127.0.0.1", port), timeout=15) as connection:
        connection.sendall(_headers(port, authorization))
        answer = connection.recv(65536)
        rest = b""
        with contextlib.suppress(OSError):
            while chunk := connection.recv(65536):
                rest += chunk
        return answer + rest


def _push_body(port: int) -> None:
    """Send a whole 64 MiB upload without a key, as fast as the server takes it."""
    chunk = b" " * (1024 * 1024)
    with (
        socket.create_connection(("127.0.0.1", port), timeout=30) as connection,
        contextlib.suppress(OSError),
    ):
        connection.sendall(_headers(port, None))
        for _ in range(BODY_BYTES // len(chunk)):
            connection.sendall(chunk)
        connection.recv(65536)


@pytest.mark.slow
def test_unauthenticated_uploads_are_refused_before_their_body(
    server_environment: dict[str, str],
) -> None:
    server = Server(server_environment)
    server.start()
    try:
        assert server.process is not None
        answer = _status_before_body(server.port, None)
        assert answer.startswith(b"HTTP/1.1 401"), answer[:200]
        assert b'"code":"unauthenticated"' in answer and b"connection: close" in answer.lower()
        answer = _status_before_body(server.port, "Bearer uavp_wrong")
        assert answer.startswith(b"HTTP/1.1 401") and b'"code":"invalid_token"' in answer
        before_kib = _vm_peak_kib(server.process.pid)
        threads = [
            threading.Thread(target=_push_body, args=(server.port,)) for _ in range(CONNECTIONS)
        ]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(timeout=120)
        grown_mib = (_vm_peak_kib(server.process.pid) - before_kib) / 1024
        print(f"peak RSS grew {grown_mib:.1f} MiB for {CONNECTIONS} x 64 MiB without a key")
        assert grown_mib < 32, grown_mib
        assert server.process.poll() is None
    finally:
        server.stop()


def test_a_body_without_a_good_key_is_never_read(client: TestClient) -> None:
    """In process, on both databases: the app answers 401 without asking for the body."""
    app: Any = client.app
    answers: list[dict[str, Any]] = []

    async def receive() -> dict[str, Any]:
        raise AssertionError("the body was read before the key was checked")

    async def send(message: dict[str, Any]) -> None:
        answers.append(message)

    for authorization in (None, b"Bearer uavp_not-a-key"):
        headers = [(b"content-length", str(BODY_BYTES).encode())]
        if authorization is not None:
            headers.append((b"authorization", authorization))
        scope = {
            "type": "http",
            "asgi": {"version": "3.0"},
            "http_version": "1.1",
            "method": "PUT",
            "scheme": "http",
            "path": "/v1/cities/x/buildings",
            "raw_path": b"/v1/cities/x/buildings",
            "query_string": b"",
            "headers": headers,
            "client": ("127.0.0.1", 1),
            "server": ("127.0.0.1", 80),
        }
        answers.clear()
        anyio.run(app, scope, receive, send)
        assert answers[0]["status"] == 401
        assert (b"connection", b"close") in answers[0]["headers"]


def test_a_good_key_still_uploads(client: TestClient) -> None:
    city = client.post("/v1/cities", json={"name": "c"}).json()["id"]
    empty = {"type": "FeatureCollection", "features": []}
    response = client.put(f"/v1/cities/{city}/charging-stations", json=empty)
    assert response.status_code == 200, response.text
    del client.headers["Authorization"]
    assert_problem(
        client.put(f"/v1/cities/{city}/charging-stations", json=empty), 401, "unauthenticated"
    )

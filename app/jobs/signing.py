"""Callback signatures, after the Standard Webhooks scheme (standardwebhooks.com): the signed
string is `{webhook-id}.{webhook-timestamp}.{body}`, the signature HMAC-SHA256 under the
tenant's secret, sent as `webhook-signature: v1,<base64>`; several signatures (during a secret
rotation) are separated by spaces. The timestamp (Unix seconds) is signed too, so a receiver
that refuses old timestamps refuses replays."""

from __future__ import annotations

import base64
import hashlib
import hmac
import secrets
import time
from collections.abc import Mapping, Sequence

SECRET_PREFIX = "whsec_"
SECRET_BYTES = 32
REPLAY_TOLERANCE_S = 300

ID_HEADER = "webhook-id"
TIMESTAMP_HEADER = "webhook-timestamp"
SIGNATURE_HEADER = "webhook-signature"


def new_secret() -> str:
    return SECRET_PREFIX + base64.b64encode(secrets.token_bytes(SECRET_BYTES)).decode("ascii")


def _key(secret: str) -> bytes:
    return base64.b64decode(secret.removeprefix(SECRET_PREFIX))


def signature(secret: str, message_id: str, timestamp_s: int, body: bytes) -> str:
    signed = f"{message_id}.{timestamp_s}.".encode() + body
    digest = hmac.new(_key(secret), signed, hashlib.sha256).digest()
    return "v1," + base64.b64encode(digest).decode("ascii")


def signed_headers(
    secrets_in_use: Sequence[str], message_id: str, body: bytes, timestamp_s: int | None = None
) -> dict[str, str]:
    timestamp_s = int(time.time()) if timestamp_s is None else timestamp_s
    return {
        ID_HEADER: message_id,
        TIMESTAMP_HEADER: str(timestamp_s),
        SIGNATURE_HEADER: " ".join(
            signature(secret, message_id, timestamp_s, body) for secret in secrets_in_use
        ),
    }


def verify(
    secret: str,
    headers: Mapping[str, str],
    body: bytes,
    now_s: float | None = None,
    tolerance_s: float = REPLAY_TOLERANCE_S,
) -> bool:
    """What a receiver does: a fresh timestamp and one matching signature (constant-time)."""
    try:
        message_id = headers[ID_HEADER]
        timestamp_s = int(headers[TIMESTAMP_HEADER])
        offered = headers[SIGNATURE_HEADER].split()
    except (KeyError, ValueError):
        return False
    now_s = time.time() if now_s is None else now_s
    if abs(now_s - timestamp_s) > tolerance_s:
        return False
    expected = signature(secret, message_id, timestamp_s, body)
    return any(hmac.compare_digest(expected, candidate) for candidate in offered)

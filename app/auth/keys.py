"""Key material: generation, hashing and the prefix used to find a key's row."""

from __future__ import annotations

import hashlib
import hmac
import secrets

KEY_PREFIX = "uavp_"
PREFIX_LENGTH = 12


def generate_key() -> str:
    """A new key: a recognisable marker plus 240 random bits (URL-safe base64)."""
    return KEY_PREFIX + secrets.token_urlsafe(30)


def key_hash(key: str) -> str:
    """SHA-256 of the key. A plain (unsalted) hash suffices: keys are random with 240 bits of
    entropy, so there is nothing to brute-force, and lookups stay one indexed query."""
    return hashlib.sha256(key.encode("utf-8")).hexdigest()


def key_prefix(key: str) -> str:
    return key[:PREFIX_LENGTH]


def matches(key: str, stored_hash: str) -> bool:
    return hmac.compare_digest(key_hash(key), stored_hash)

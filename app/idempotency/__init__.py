"""Idempotency-Key (draft-ietf-httpapi-idempotency-key-header) for POST /v1/plans."""

"""Key management endpoints (admin keys only)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Path, Query, Response, status

from app.auth.deps import AdminPrincipal
from app.auth.schemas import TENANT_PATTERN, KeyCreate, KeyCreated, KeyOut, KeyPage
from app.auth.service import KeyService
from app.common.pagination import Paging
from app.common.responses import created
from app.deps import SessionDep
from app.errors import problem_responses

router = APIRouter(prefix="/v1/keys", tags=["keys"])


def key_service(session: SessionDep, _: AdminPrincipal) -> KeyService:
    return KeyService(session)


Keys = Annotated[KeyService, Depends(key_service)]
KeyId = Annotated[str, Path(max_length=64)]


@router.post(
    "",
    operation_id="createKey",
    status_code=status.HTTP_201_CREATED,
    responses={
        **created(
            "The new key, with its secret (only here); `Location` is its URL.", "/v1/keys/{key_id}"
        ),
        **problem_responses(400, 422),
    },
)
def create_key(body: KeyCreate, keys: Keys, response: Response) -> KeyCreated:
    """Create a key for a tenant (created on first use). The key is in this answer only."""
    key = keys.create(body)
    response.headers["Location"] = f"{router.prefix}/{key.id}"
    return key


@router.get("", operation_id="listKeys", responses=problem_responses(422))
def list_keys(
    keys: Keys,
    page: Paging,
    tenant: Annotated[
        str | None, Query(pattern=TENANT_PATTERN, description="Only this tenant's keys.")
    ] = None,
) -> KeyPage:
    """Keys of every tenant (or one), revoked ones included; never a secret or a hash."""
    return keys.page(tenant, page)


@router.get("/{key_id}", operation_id="getKey", responses=problem_responses(404))
def get_key(key_id: KeyId, keys: Keys) -> KeyOut:
    """One key, revoked or not; never its secret or hash."""
    return keys.get(key_id)


@router.delete(
    "/{key_id}",
    operation_id="revokeKey",
    status_code=status.HTTP_204_NO_CONTENT,
    responses=problem_responses(404),
)
def revoke_key(key_id: KeyId, keys: Keys) -> None:
    """Revoke a key: from the next request on it answers 401 `invalid_token`."""
    keys.revoke(key_id)

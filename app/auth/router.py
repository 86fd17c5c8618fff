"""Key management endpoints (admin keys only)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Path, Query, status

from app.auth.deps import AdminPrincipal
from app.auth.schemas import TENANT_PATTERN, KeyCreate, KeyCreated, KeyPage
from app.auth.service import KeyService
from app.common.pagination import Paging
from app.deps import SessionDep
from app.errors import problem_responses

router = APIRouter(prefix="/v1/keys", tags=["keys"])


def key_service(session: SessionDep, _: AdminPrincipal) -> KeyService:
    return KeyService(session)


Keys = Annotated[KeyService, Depends(key_service)]


@router.post("", status_code=status.HTTP_201_CREATED, responses=problem_responses(400, 422))
def create_key(body: KeyCreate, keys: Keys) -> KeyCreated:
    """Create a key for a tenant (created on first use). The key is in this answer only."""
    return keys.create(body)


@router.get("", responses=problem_responses(422))
def list_keys(
    keys: Keys,
    page: Paging,
    tenant: Annotated[
        str | None, Query(pattern=TENANT_PATTERN, description="Only this tenant's keys.")
    ] = None,
) -> KeyPage:
    """Keys of every tenant (or one), revoked ones included; never a secret or a hash."""
    return keys.page(tenant, page)


@router.delete(
    "/{key_id}", status_code=status.HTTP_204_NO_CONTENT, responses=problem_responses(404)
)
def revoke_key(key_id: Annotated[str, Path(max_length=64)], keys: Keys) -> None:
    """Revoke a key: from the next request on it answers 401 `invalid_token`."""
    keys.revoke(key_id)

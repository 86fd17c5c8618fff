"""The callback as OpenAPI declares it (FastAPI `callbacks=`): what the service POSTs to a
job's `callback_url`. The route is never served; it only documents the request."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Header

from app.jobs.schemas import JobEvent

job_callbacks = APIRouter()

SIGNATURE_DESCRIPTION = (
    "`v1,<base64 HMAC-SHA256>` of `{webhook-id}.{webhook-timestamp}.{raw body}` under the "
    "tenant's secret (GET /v1/callbacks/secret: the base64 after `whsec_` is the key); two "
    "space-separated signatures during a secret rotation. Refuse a timestamp more than 5 "
    "minutes off (replay), compare in constant time."
)


@job_callbacks.post(
    "{$request.body#/callback_url}",
    name="planJobFinished",
    summary="The job's result, sent once when it succeeded or failed",
    responses={200: {"description": "Any 2xx: delivered. Anything else is retried."}},
)
def plan_job_finished(
    body: JobEvent,
    webhook_id: Annotated[
        str, Header(alias="webhook-id", description="The job's id: the same on every retry.")
    ],
    webhook_timestamp: Annotated[
        str, Header(alias="webhook-timestamp", description="Unix seconds, signed.")
    ],
    webhook_signature: Annotated[
        str, Header(alias="webhook-signature", description=SIGNATURE_DESCRIPTION)
    ],
) -> None:
    """Retried with exponential backoff (PLANNER_CALLBACK_BACKOFF_S, doubling, at most
    PLANNER_CALLBACK_MAX_ATTEMPTS deliveries) until a 2xx; redirects are not followed."""

"""Examples of job bodies, for the OpenAPI document (a job of the demo city)."""

from __future__ import annotations

from typing import Any

JOB: dict[str, Any] = {
    "id": "01a2778e4c1d2f0a9b3c5d7e9f1a2b3c",
    "status": "succeeded",
    "progress": 1.0,
    "created_at": "2026-12-15T09:30:00+00:00",
    "started_at": "2026-12-15T09:30:00.120000+00:00",
    "finished_at": "2026-12-15T09:30:01.480000+00:00",
    "attempts": 1,
    "city_id": "01a27789672fa4d5ab3e098835643559",
    "deliveries": 3,
    "plan_id": "01a2778e4f6a7b8c9d0e1f2a3b4c5d6e",
    "plan_url": "/v1/plans/01a2778e4f6a7b8c9d0e1f2a3b4c5d6e",
    "problem": None,
    "callback": None,
}

JOB_PAGE: dict[str, Any] = {"items": [JOB], "next_cursor": None}

CALLBACK_SECRET: dict[str, Any] = {
    "secret": "whsec_EXAMPLEnotarealsecretEXAMPLEnotarealsecret=",
    "created_at": "2026-12-15T09:00:00+00:00",
    "previous_valid_until": None,
}

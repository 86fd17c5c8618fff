"""Cursor pagination: every list endpoint takes `limit` and `cursor` and answers with the
cursor of the next page (None on the last page). Cursors are the last id seen, so a page never
shifts when items are added."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, Query, Request
from pydantic import BaseModel, Field

from app.errors import InvalidCursor, UnprocessableError


class PageMeta(BaseModel):
    next_cursor: str | None = Field(default=None, description="Pass as `cursor` for the next page.")


@dataclass(frozen=True)
class PageParams:
    limit: int
    cursor: str | None


def page_params(
    request: Request,
    limit: Annotated[
        int | None, Query(ge=1, description="Page size (default and maximum are settings).")
    ] = None,
    cursor: Annotated[str | None, Query(max_length=64, description="From `next_cursor`.")] = None,
) -> PageParams:
    settings = request.app.state.resources.settings
    if limit is not None and limit > settings.max_page_size:
        raise UnprocessableError(f"limit must be at most {settings.max_page_size}")
    if cursor is not None and not (cursor.isascii() and cursor.isalnum()):
        raise InvalidCursor()
    return PageParams(limit=limit or settings.default_page_size, cursor=cursor)


Paging = Annotated[PageParams, Depends(page_params)]

MAX_INTEGER_CURSOR = 2**31 - 1
"""The largest number a cursor may hold: the columns it is compared with are 32-bit integers,
and a larger one would fail in the database (SQLite overflows, PostgreSQL refuses), a 500."""


def integer_cursor(text: str) -> int:
    """A cursor part that is a row number or version: ASCII digits, at most MAX_INTEGER_CURSOR."""
    if not (text.isascii() and text.isdigit()) or int(text) > MAX_INTEGER_CURSOR:
        raise InvalidCursor()
    return int(text)

"""`GET /problems` and `GET /problems/{code}`: public (a client without a key must be able to
read what `unauthenticated` means) and touching nothing but the catalogue."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path
from fastapi.responses import HTMLResponse

from app.errors import CATALOGUE, NotFoundError, problem_responses
from app.problems.pages import index_page, problem_page

router = APIRouter(prefix="/problems", tags=["problems"])

HTML_EXAMPLE = (
    '<!doctype html>\n<html lang="en">\n<head><meta charset="utf-8"><title>no_path: No safe '
    "path</title></head>\n<body>\n<h1>No safe path</h1>\n...</body>\n</html>\n"
)


def _html(description: str) -> dict[int | str, dict[str, object]]:
    return {200: {"description": description, "content": {"text/html": {"example": HTML_EXAMPLE}}}}


@router.get(
    "",
    operation_id="listProblemTypes",
    response_class=HTMLResponse,
    responses=_html("An HTML table of every problem code, with its status and title."),
)
def list_problem_types() -> HTMLResponse:
    """Every problem type of the service, linked to its page."""
    return HTMLResponse(index_page())


@router.get(
    "/{code}",
    operation_id="getProblemType",
    response_class=HTMLResponse,
    responses={
        **_html("An HTML page: code, title, HTTP status, what it means, what to do."),
        **problem_responses(404),
    },
)
def get_problem_type(
    code: Annotated[str, Path(max_length=64, description="A problem `code`.")],
) -> HTMLResponse:
    """The page a problem's `type` (`/problems/{code}`) points at."""
    problem = CATALOGUE.get(code)
    if problem is None:
        raise NotFoundError(f"no problem type {code!r}")
    return HTMLResponse(problem_page(problem))

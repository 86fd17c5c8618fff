"""Short human pages of the problem types (RFC 9457 section 3.1.1: a type URI should, when
dereferenced, document the problem for people). Plain HTML, no scripts, no styles; everything
shown comes from the catalogue in `app/errors.py` and is escaped."""

from __future__ import annotations

from html import escape
from http import HTTPStatus

from app.errors import CATALOGUE, ProblemType

INDEX_PATH = "/problems"


def _document(title: str, body: str) -> str:
    return (
        '<!doctype html>\n<html lang="en">\n<head><meta charset="utf-8">'
        f"<title>{escape(title)}</title></head>\n<body>\n{body}</body>\n</html>\n"
    )


def _status_line(status: int) -> str:
    try:
        return f"{status} {HTTPStatus(status).phrase}"
    except ValueError:
        return str(status)


def _inline_code(text: str) -> str:
    """Escape `text`, showing its `backquoted` spans as code."""
    parts = escape(text).split("`")
    return "".join(f"<code>{part}</code>" if i % 2 else part for i, part in enumerate(parts))


def problem_page(problem: ProblemType) -> str:
    body = (
        f"<h1>{escape(problem.title)}</h1>\n"
        f"<dl>\n<dt>Code</dt><dd><code>{escape(problem.code)}</code></dd>\n"
        f"<dt>HTTP status</dt><dd>{escape(_status_line(problem.status))}</dd>\n"
        f"<dt>Type</dt><dd><code>{escape(problem.uri)}</code></dd>\n</dl>\n"
        f"<h2>What it means</h2>\n<p>{_inline_code(problem.meaning)}</p>\n"
        f"<h2>What to do</h2>\n<p>{_inline_code(problem.remedy)}</p>\n"
        "<p>Answers with this code are <code>application/problem+json</code> (RFC 9457); "
        "<code>detail</code> and <code>errors</code> say what was wrong with the request. "
        f'<a href="{INDEX_PATH}">Every problem type</a>.</p>\n'
    )
    return _document(f"{problem.code}: {problem.title}", body)


def index_page() -> str:
    rows = "".join(
        f'<tr><td><a href="{escape(problem.uri)}"><code>{escape(problem.code)}</code></a></td>'
        f"<td>{problem.status}</td><td>{escape(problem.title)}</td></tr>\n"
        for problem in sorted(CATALOGUE.values(), key=lambda p: (p.status, p.code))
    )
    body = (
        "<h1>Problem types</h1>\n<p>Every error of this service is "
        "<code>application/problem+json</code> with a stable <code>code</code>; its "
        "<code>type</code> links here.</p>\n"
        f"<table>\n<tr><th>code</th><th>status</th><th>title</th></tr>\n{rows}</table>\n"
    )
    return _document("Problem types", body)

#!/usr/bin/env bash
# Install the project and its test tools into ./.venv, check lint, format and strict types, then
# run the whole test suite.
# PostgreSQL tests run when PLANNER_TEST_POSTGRES_URL is set (.ci/run sets it).
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install -q --disable-pip-version-check -c constraints.txt -e ".[dev]"
# Lint, format and strict types first: they are what a reviewer reads, and they fail fast.
.venv/bin/ruff check .
.venv/bin/ruff format --check .
.venv/bin/mypy
exec .venv/bin/python -m pytest -n 2 "$@"

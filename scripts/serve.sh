#!/usr/bin/env bash
# One command on a fresh machine: create .venv, install, migrate, seed the demo city (idempotent)
# and serve the API on http://127.0.0.1:8000 (SQLite under ./var unless PLANNER_DATABASE_URL is set).
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
HOST=${HOST:-127.0.0.1}
PORT=${PORT:-8000}
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install -q --disable-pip-version-check -c constraints.txt -e .
.venv/bin/python -m app seed-demo
echo "Serving the planner API on http://${HOST}:${PORT} (docs: http://${HOST}:${PORT}/docs; demo city and vehicle id: demo)"
PLANNER_MIGRATE_ON_STARTUP=false exec .venv/bin/python -m uvicorn app.main:app --host "$HOST" --port "$PORT"

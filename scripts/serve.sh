#!/usr/bin/env bash
# One command on a fresh machine: create .venv, install, migrate, seed the demo city (idempotent)
# and serve the API on http://127.0.0.1:8000 (SQLite under ./var unless PLANNER_DATABASE_URL is set).
# Every /v1 endpoint needs `Authorization: Bearer <key>`: the platform admin key is PLANNER_ADMIN_API_KEY
# when set, else one generated on the first run and kept in ./var/admin-api-key (mode 600).
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
HOST=${HOST:-127.0.0.1}
PORT=${PORT:-8000}
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install -q --disable-pip-version-check -c constraints.txt -e .
.venv/bin/python -m app seed-demo
if [ -z "${PLANNER_ADMIN_API_KEY:-}" ]; then
  mkdir -p var
  if [ ! -s var/admin-api-key ]; then
    (umask 077 && .venv/bin/python -c 'import secrets; print("uavp_" + secrets.token_urlsafe(30))' > var/admin-api-key)
  fi
  PLANNER_ADMIN_API_KEY=$(cat var/admin-api-key)
fi
export PLANNER_ADMIN_API_KEY
echo "Serving the planner API on http://${HOST}:${PORT} (docs: http://${HOST}:${PORT}/docs; demo city and vehicle id: demo)"
echo "Authenticate with: -H 'Authorization: Bearer ${PLANNER_ADMIN_API_KEY}'  (platform admin key, tenant 'default'; kept in var/admin-api-key unless PLANNER_ADMIN_API_KEY is set)"
PLANNER_MIGRATE_ON_STARTUP=false exec .venv/bin/python -m uvicorn app.main:app --host "$HOST" --port "$PORT" --no-access-log

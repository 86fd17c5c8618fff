# The planning API: python slim, dependencies pinned by constraints.txt, run as a non-root user.
# Migrations run in the compose `migrate` service (python -m app migrate) before the API starts;
# standalone, the API migrates at startup (PLANNER_MIGRATE_ON_STARTUP, default true).
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /srv/planner
COPY pyproject.toml constraints.txt alembic.ini ./
COPY core ./core
COPY app ./app
COPY bench ./bench
COPY migrations ./migrations
# Editable: the code, alembic.ini and migrations/ stay together under /srv/planner, which is
# where app.db.migrate looks for them.
RUN pip install -c constraints.txt -e . \
    && useradd --system --uid 10001 --home-dir /srv/planner planner \
    && mkdir -p /srv/planner/var \
    && chown planner /srv/planner/var

USER planner
ENV PLANNER_DATABASE_URL=sqlite:////srv/planner/var/planner.db
EXPOSE 8000
HEALTHCHECK --interval=10s --timeout=3s --retries=3 \
    CMD python -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/healthz')"
# The service writes its own JSON access log; uvicorn's would print raw query strings.
CMD ["uvicorn", "app.main:app", "--host", "0.0.0.0", "--port", "8000", "--no-access-log"]

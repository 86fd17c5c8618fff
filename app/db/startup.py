"""Migrating at startup without dying when the database is down.

With PLANNER_MIGRATE_ON_STARTUP the app used to run `alembic upgrade head` in its lifespan and
exit when the database could not be reached, so an orchestrator restarting the database and
the API together could leave the API crash-looping. Now a connection failure starts a
background thread that retries every `RETRY_INTERVAL_S` until the migration succeeds (then runs
the startup housekeeping); meanwhile the process serves: `/healthz` 200, `/readyz` 503
`not_ready`, every other request 503 `not_ready` with Retry-After (the schema may not exist
yet, and a query against a missing table must not become a 500). Any other migration failure
(a broken script) still stops the startup.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable

from sqlalchemy import Engine
from sqlalchemy.exc import SQLAlchemyError

from app.db.migrate import upgrade_to_head
from app.errors import DATABASE_RETRY_AFTER_S, NotReady, is_connection_error

RETRY_INTERVAL_S = float(DATABASE_RETRY_AFTER_S)

logger = logging.getLogger(__name__)


class StartupMigration:
    """The schema's state as this process knows it: migrated, or still being retried."""

    def __init__(self, engine: Engine, after: Callable[[], None]) -> None:
        self.engine = engine
        self.after = after
        self.pending = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def run(self) -> None:
        """Migrate now; if the database cannot be reached, keep retrying in the background."""
        if self._attempt():
            self.after()
            return
        self.pending.set()
        self._thread = threading.Thread(target=self._retry, name="startup-migration", daemon=True)
        self._thread.start()

    def require_migrated(self) -> None:
        """Refuse a request while the migration is still pending: 503 `not_ready`."""
        if self.pending.is_set():
            raise NotReady(
                "the database is not migrated yet (it could not be reached at startup); retry",
                headers={"Retry-After": str(DATABASE_RETRY_AFTER_S)},
            )

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10)

    def _attempt(self) -> bool:
        """True once migrated; False when the database could not be reached."""
        try:
            upgrade_to_head(self.engine)
        except SQLAlchemyError as exc:
            if not is_connection_error(exc):
                raise
            logger.warning(
                "migration at startup failed: database unreachable (%s); retrying every %g s",
                type(exc).__name__,
                RETRY_INTERVAL_S,
            )
            return False
        return True

    def _retry(self) -> None:
        while not self._stop.wait(RETRY_INTERVAL_S):
            try:
                if not self._attempt():
                    continue
                self.after()
            except Exception:
                logger.exception("migration at startup failed; not retrying")
                return
            self.pending.clear()
            logger.info("database migrated after it came back")
            return

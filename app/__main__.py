"""Command line: `python -m app migrate` (alembic upgrade head on PLANNER_DATABASE_URL) and
`python -m app seed-demo` (migrate, then create the demo city, stations and vehicle)."""

from __future__ import annotations

import argparse
import sys

from app.db.migrate import upgrade_to_head
from app.demo import DEMO_ID, seed_demo
from app.ops.metrics import Metrics
from app.resources import build_resources
from app.settings import Settings


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m app")
    parser.add_argument("command", choices=["migrate", "seed-demo"])
    args = parser.parse_args(argv)
    resources = build_resources(Settings(), Metrics())
    try:
        upgrade_to_head(resources.engine)
        if args.command == "seed-demo":
            with resources.sessionmaker() as session:
                created = seed_demo(session, resources)
            print(
                f"demo city {DEMO_ID!r} and vehicle {DEMO_ID!r} "
                f"{'created' if created else 'already present'}"
            )
    finally:
        resources.engine.dispose()
    return 0


if __name__ == "__main__":
    sys.exit(main())

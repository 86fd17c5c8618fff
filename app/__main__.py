"""Command line: `python -m app migrate` (alembic upgrade head on PLANNER_DATABASE_URL),
`python -m app seed-demo` (migrate, then create the demo city, stations and vehicle in the
tenant `default`; `--print-key` also creates a dispatcher-capable admin key for it and prints
it), and `python -m app keys create --role ROLE --tenant NAME` (prints a new key, once; an admin key
made here is a platform key, which manages the keys of every tenant)."""

from __future__ import annotations

import argparse
import sys

from app.auth.models import DEFAULT_TENANT_ID
from app.auth.schemas import ROLES, TENANT_PATTERN, KeyCreate
from app.auth.service import KeyService
from app.db.migrate import upgrade_to_head
from app.demo import DEMO_ID, seed_demo
from app.ops.metrics import Metrics
from app.resources import build_resources
from app.settings import Settings


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m app")
    commands = parser.add_subparsers(dest="command", required=True)
    commands.add_parser("migrate", help="alembic upgrade head")
    seed = commands.add_parser("seed-demo", help="create the demo city, stations and vehicle")
    seed.add_argument(
        "--print-key",
        action="store_true",
        help="also create an admin key of the tenant `default` and print it",
    )
    keys = commands.add_parser("keys", help="manage API keys")
    key_commands = keys.add_subparsers(dest="keys_command", required=True)
    create = key_commands.add_parser("create", help="create a key and print it once")
    create.add_argument("--role", choices=ROLES, required=True)
    create.add_argument("--tenant", required=True, help=f"tenant name ({TENANT_PATTERN})")
    create.add_argument("--name", default=None, help="a label for people")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    resources = build_resources(Settings(), Metrics())
    try:
        upgrade_to_head(resources.engine)
        with resources.sessionmaker() as session:
            if args.command == "seed-demo":
                created = seed_demo(session, resources)
                print(
                    f"demo city {DEMO_ID!r} and vehicle {DEMO_ID!r} "
                    f"{'created' if created else 'already present'}"
                )
                if args.print_key:
                    key = KeyService(session).create_platform(
                        KeyCreate(role="admin", tenant=DEFAULT_TENANT_ID, name="seed-demo")
                    )
                    print(f"API key (admin, tenant {DEFAULT_TENANT_ID!r}): {key.key}")
            elif args.command == "keys":
                key = KeyService(session).create_platform(
                    KeyCreate(role=args.role, tenant=args.tenant, name=args.name)
                )
                print(key.key)
                print(
                    f"key {key.id} ({key.role}, tenant {key.tenant!r}); shown only now",
                    file=sys.stderr,
                )
    finally:
        resources.engine.dispose()
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Write the app's OpenAPI document to openapi/openapi.json (`python -m app.export_openapi`),
or with `--check` fail when the committed file differs from what the code generates."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from app.factory import create_app
from app.settings import Settings

OPENAPI_PATH = Path(__file__).resolve().parents[1] / "openapi" / "openapi.json"


def openapi_text() -> str:
    """The document, deterministic (sorted keys) so the committed file diffs cleanly. Built
    from default settings: the document does not depend on the environment."""
    app = create_app(Settings(database_url="sqlite://"))
    return json.dumps(app.openapi(), indent=2, sort_keys=True, ensure_ascii=False) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m app.export_openapi")
    parser.add_argument("--check", action="store_true", help="fail if the file is stale")
    args = parser.parse_args(argv)
    text = openapi_text()
    if args.check:
        if not OPENAPI_PATH.exists() or OPENAPI_PATH.read_text(encoding="utf-8") != text:
            print(f"{OPENAPI_PATH} is stale: run python -m app.export_openapi", file=sys.stderr)
            return 1
        return 0
    OPENAPI_PATH.write_text(text, encoding="utf-8")
    print(f"wrote {OPENAPI_PATH}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env bash
# Refresh the deck.gl files the plan view inlines (app/views/vendor/), from the npm registry.
#   bash scripts/vendor_deckgl.sh 9.4.0
# Then update VENDOR_FILES in app/views/page.py and the table in app/views/vendor/README.md.
set -euo pipefail
VERSION=${1:?usage: vendor_deckgl.sh VERSION}
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
cd "$WORK"
for package in core layers; do
  npm pack --silent "@deck.gl/$package@$VERSION" > /dev/null
  mkdir "$package" && tar xzf "deck.gl-$package-$VERSION.tgz" -C "$package"
  target="$ROOT/app/views/vendor/deck.gl-$package-$VERSION.min.js"
  cp "$package/package/dist.min.js" "$target"
  size=$(stat -c %s "$target")
  if [ "$size" -ge 2097152 ]; then echo "$target is $size bytes (limit 2 MiB)" >&2; exit 1; fi
  echo "$target: $size bytes"
done
cp core/package/LICENSE "$ROOT/app/views/vendor/LICENSE-deck.gl"

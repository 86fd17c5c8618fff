"""A plan seen by people: one self-contained HTML page (deck.gl vendored, data embedded)."""

"""Problem types: the page each error code's `type` URI points at."""

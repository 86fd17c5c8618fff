"""What is in the sky over a city, and whether a point or a segment is clear of it."""

"""Plans: delivery jobs planned in one city version, stored with their result."""

"""Cities: a name, a fixed centre (and so a local projection) and versioned building sets."""

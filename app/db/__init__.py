"""Database plumbing shared by every domain: declarative base, engine, sessions, migrations."""

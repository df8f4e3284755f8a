"""Persistence: SQLModel tables and database sessions (the source of truth)."""

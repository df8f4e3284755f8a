"""Accounts: users with roles, password hashing, browser sessions, API tokens, the route access policy."""

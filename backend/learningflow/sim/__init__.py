"""Driving scenarios, curriculum set and the reward plug point (no web, no Celery)."""

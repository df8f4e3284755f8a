"""Celery app and tasks: thin shells that call the domain core in `learningflow.runs`."""

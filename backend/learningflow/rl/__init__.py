"""Staged RL training: curriculum sampling, episode recording, checkpoints (no web, no Celery)."""

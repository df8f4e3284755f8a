"""LearningFlow Studio: human-in-the-loop curriculum and reward design for driving policies."""

__version__ = "0.1.0"

"""The task queue as the core sees it: the Celery app's broker settings and a Dispatcher that sends work
by task name. The worker package defines the tasks on this same app; the core never imports the worker."""

from learningflow.queue.app import get_celery
from learningflow.queue.dispatch import CeleryDispatcher, fan_out_evaluation

__all__ = ["CeleryDispatcher", "fan_out_evaluation", "get_celery"]

"""The Celery app: Redis when REDIS_URL is set, else kombu's filesystem transport (no service needed)."""

from __future__ import annotations

from functools import cache

from celery import Celery

from learningflow.settings import Settings, get_settings


def broker_config(settings: Settings) -> dict:
    """Broker URL and options for the configured mode."""
    if settings.redis_url:
        # Stages must stay well under the visibility timeout or Redis redelivers them mid-run.
        return {
            "broker_url": settings.redis_url,
            "broker_transport_options": {"visibility_timeout": 6 * 3600},
            "result_backend": settings.redis_url,  # only evaluation cells keep results (for their chord)
        }
    queue = settings.broker_dir / "queue"
    processed = settings.broker_dir / "processed"
    control = settings.broker_dir / "control"  # exchange tables; kombu's default is the working directory
    results = settings.broker_dir / "results"
    for folder in (queue, processed, control, results):
        folder.mkdir(parents=True, exist_ok=True)
    return {
        "broker_url": "filesystem://",
        "result_backend": f"file://{results}",
        "broker_transport": "learningflow.queue.fsbroker:Transport",  # atomic puts (kombu's race)
        "broker_transport_options": {
            "data_folder_in": str(queue),
            "data_folder_out": str(queue),
            "processed_folder": str(processed),
            "control_folder": str(control),
            "store_processed": False,
            "polling_interval": 0.2,  # s
        },
    }


def make_celery(settings: Settings | None = None) -> Celery:
    settings = settings or get_settings()
    app = Celery("learningflow")
    app.conf.update(
        **broker_config(settings),
        task_ignore_result=True,
        task_acks_late=True,  # a killed worker's stage is redelivered, and stages are idempotent
        worker_prefetch_multiplier=1,
        task_reject_on_worker_lost=True,
        broker_connection_retry_on_startup=True,
        worker_hijack_root_logger=False,
    )
    return app


@cache
def get_celery() -> Celery:
    """The process's one Celery app (the web server sends on it; the worker adds its tasks to it)."""
    return make_celery()

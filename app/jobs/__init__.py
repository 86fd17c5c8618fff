"""Asynchronous plan jobs: `POST /v1/plans` answered 202, run by a worker (Celery with a broker,
an in-process pool without one), polled at `/v1/jobs/{id}`, reported to a signed callback."""

# Deployed mode: PostgreSQL, Redis, the web app and N workers (scale with --scale worker=N).
services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: learningflow
      POSTGRES_PASSWORD: learningflow
      POSTGRES_DB: learningflow
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U learningflow"]
      interval: 5s
      retries: 10

  redis:
    image: redis:7
    command: ["redis-server", "--save", "", "--appendonly", "no"]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      retries: 10

  migrate:
    build: .
    command: ["learningflow", "migrate"]
    environment: &app-env
      DATABASE_URL: postgresql+psycopg://learningflow:learningflow@postgres:5432/learningflow
      REDIS_URL: redis://redis:6379/0
      LEARNINGFLOW_DATA_DIR: /data
      # Refuse to start without them: the key signs CSRF tokens, the password is the first admin's.
      LEARNINGFLOW_SECRET_KEY: ${LEARNINGFLOW_SECRET_KEY:?set LEARNINGFLOW_SECRET_KEY to a long random string}
      LEARNINGFLOW_ADMIN_PASSWORD: ${LEARNINGFLOW_ADMIN_PASSWORD:?set LEARNINGFLOW_ADMIN_PASSWORD for the first admin}
    volumes:
      - appdata:/data
    depends_on:
      postgres:
        condition: service_healthy

  web:
    build: .
    command: ["learningflow", "serve", "--host", "0.0.0.0", "--port", "8000"]
    environment: *app-env
    volumes:
      - appdata:/data
    ports:
      - "8000:8000"
    depends_on:
      migrate:
        condition: service_completed_successfully
      redis:
        condition: service_healthy

  worker:
    build: .
    command: ["learningflow", "worker", "--concurrency", "2"]
    environment: *app-env
    volumes:
      - appdata:/data
    depends_on:
      migrate:
        condition: service_completed_successfully
      redis:
        condition: service_healthy

  flower:
    build: .
    command: ["celery", "-A", "learningflow_worker.app:celery_app", "flower", "--port=5555"]
    environment: *app-env
    ports:
      - "5555:5555"
    depends_on:
      redis:
        condition: service_healthy

volumes:
  pgdata:
  appdata:

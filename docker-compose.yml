# The API on PostgreSQL: `docker compose up`. The `migrate` service applies the migrations
# once the database is healthy; the API starts only after it has completed successfully.
# Asynchronous plan jobs go through `redis` to the Celery `worker` (scale it:
# `docker compose up --scale worker=4`); every API process and worker shares the one database.
services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: planner
      POSTGRES_PASSWORD: planner
      POSTGRES_DB: planner
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U planner -d planner"]
      interval: 5s
      timeout: 3s
      retries: 10

  redis:
    image: redis:7
    command: ["redis-server", "--save", "", "--appendonly", "no"]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 10

  migrate:
    build: .
    command: ["python", "-m", "app", "migrate"]
    environment:
      PLANNER_DATABASE_URL: postgresql+psycopg://planner:planner@postgres:5432/planner
    depends_on:
      postgres:
        condition: service_healthy

  api:
    build: .
    environment:
      PLANNER_DATABASE_URL: postgresql+psycopg://planner:planner@postgres:5432/planner
      PLANNER_MIGRATE_ON_STARTUP: "false"
      PLANNER_PLANNING_TIME_BUDGET_S: "10"
      PLANNER_BROKER_URL: redis://redis:6379/0
      # The first admin key (stored hashed at startup): set your own in the environment.
      PLANNER_ADMIN_API_KEY: ${PLANNER_ADMIN_API_KEY:?set PLANNER_ADMIN_API_KEY (24+ characters)}
    ports:
      - "127.0.0.1:8000:8000"
    depends_on:
      postgres:
        condition: service_healthy
      redis:
        condition: service_healthy
      migrate:
        condition: service_completed_successfully

  worker:
    build: .
    # One planning process per container (prefork, -c 1): scale with --scale worker=N.
    command: ["celery", "-A", "app.worker", "worker", "-c", "1", "--loglevel", "INFO"]
    environment:
      PLANNER_DATABASE_URL: postgresql+psycopg://planner:planner@postgres:5432/planner
      PLANNER_MIGRATE_ON_STARTUP: "false"
      PLANNER_PLANNING_TIME_BUDGET_S: "10"
      PLANNER_BROKER_URL: redis://redis:6379/0
    healthcheck:
      disable: true
    depends_on:
      postgres:
        condition: service_healthy
      redis:
        condition: service_healthy
      migrate:
        condition: service_completed_successfully

volumes:
  pgdata:

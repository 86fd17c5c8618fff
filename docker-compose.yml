# The API on PostgreSQL: `docker compose up`. The `migrate` service applies the migrations
# once the database is healthy; the API starts only after it has completed successfully.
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
      # The first admin key (stored hashed at startup): set your own in the environment.
      PLANNER_ADMIN_API_KEY: ${PLANNER_ADMIN_API_KEY:?set PLANNER_ADMIN_API_KEY (24+ characters)}
    ports:
      - "127.0.0.1:8000:8000"
    depends_on:
      postgres:
        condition: service_healthy
      migrate:
        condition: service_completed_successfully

volumes:
  pgdata:

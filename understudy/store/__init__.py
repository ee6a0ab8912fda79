"""Storage: case bases, weight sets, teams and imports in SQLite or Postgres."""

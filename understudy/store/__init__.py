"""Storage: case bases, weight sets, teams, imports, training jobs (`jobs`) and uploaded
matches' replays (`matches`) in SQLite or Postgres.

The one place SQLAlchemy lives; what it hands out are small frozen values, never ORM objects.
It sits above the core's layers, beside them: it imports `soccer`, `protocol` and `cases` (the
logs it imports and the cases it loads back) and nothing of the layers above `cases`.
"""

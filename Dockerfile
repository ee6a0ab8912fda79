# One image for every Understudy service; docker-compose.yml picks the command.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /app

COPY pyproject.toml README.md alembic.ini ./
COPY understudy ./understudy
COPY services ./services
COPY migrations ./migrations
# editable, so the migrations are found beside the code (understudy.store.engine.MIGRATIONS)
RUN pip install -e . && useradd --create-home --uid 10001 understudy \
    && mkdir -p /data && chown understudy /data
USER understudy
VOLUME ["/data"]
EXPOSE 8000 8001

ENTRYPOINT ["understudy"]
CMD ["--help"]

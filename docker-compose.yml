# Understudy on Postgres: `docker compose up` starts postgres, runs the migrations once, then the
# retrieval service (:8000, pages at /ui) and the trainer (:8001). The agent proxy runs on demand:
#   docker compose --profile record up agent_proxy_record   # record players on RCSSSERVER
#   docker compose --profile play up agent_proxy_play       # imitators join a match there
# Configuration is the environment only: UNDERSTUDY_* inside the containers, and these
# variables (from the shell or a .env file) for compose:
#   POSTGRES_PASSWORD, UNDERSTUDY_ADMIN_TOKEN, UNDERSTUDY_TOKEN (a team's token, for the proxy),
#   RCSSSERVER (host:port of the rcssserver), RETRIEVAL_PORT, TRAINER_PORT, TRAINER_WORKERS,
#   RECORD_LISTEN, PLAY_TEAM, PLAY_PLAYERS, PLAY_CASE_BASE, PLAY_WEIGHTS.
# Nothing listens beyond this host unless asked: the services are published on UNDERSTUDY_BIND
# (default 127.0.0.1; 0.0.0.0 for every interface), the record proxy on RECORD_LISTEN (default
# 127.0.0.1:6100; 0.0.0.0:6100 for players on other machines).

x-understudy: &understudy
  image: understudy:latest
  build: .
  environment: &env
    UNDERSTUDY_DATABASE_URL: postgresql://understudy:${POSTGRES_PASSWORD:-understudy}@postgres:5432/understudy
  volumes:
    - understudy-data:/data

services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: understudy
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:-understudy}
      POSTGRES_DB: understudy
    volumes:
      - postgres-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U understudy -d understudy"]
      interval: 2s
      timeout: 3s
      retries: 30

  migrate:
    <<: *understudy
    command: ["db", "upgrade"]
    restart: "no"
    depends_on:
      postgres:
        condition: service_healthy

  retrieval:
    <<: *understudy
    command: ["serve", "retrieval", "--host", "0.0.0.0", "--port", "8000", "--workers", "${RETRIEVAL_WORKERS:-2}"]
    environment:
      <<: *env
      UNDERSTUDY_ADMIN_TOKEN: ${UNDERSTUDY_ADMIN_TOKEN:?set UNDERSTUDY_ADMIN_TOKEN (it creates teams and tokens)}
    ports:
      - "${UNDERSTUDY_BIND:-127.0.0.1}:${RETRIEVAL_PORT:-8000}:8000"
    depends_on:
      migrate:
        condition: service_completed_successfully
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/readyz')"]
      interval: 5s
      timeout: 3s
      retries: 20

  trainer:
    <<: *understudy
    command: ["serve", "trainer", "--host", "0.0.0.0", "--port", "8001", "--workers", "${TRAINER_WORKERS:-2}"]
    ports:
      - "${UNDERSTUDY_BIND:-127.0.0.1}:${TRAINER_PORT:-8001}:8001"
    depends_on:
      migrate:
        condition: service_completed_successfully
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8001/health')"]
      interval: 5s
      timeout: 3s
      retries: 20

  # rcssserver moves each client to a UDP port of its own, and the proxy mirrors that with a
  # port per client: host networking keeps every one of them reachable.
  agent_proxy_record:
    <<: *understudy
    profiles: ["record"]
    network_mode: host
    command: ["proxy", "record", "--server", "${RCSSSERVER:-127.0.0.1:6000}", "--listen", "${RECORD_LISTEN:-127.0.0.1:6100}", "--out", "/data/logs"]

  agent_proxy_play:
    <<: *understudy
    profiles: ["play"]
    network_mode: host
    command: ["proxy", "play", "--server", "${RCSSSERVER:-127.0.0.1:6000}", "--team", "${PLAY_TEAM:-Understudy}", "--players", "${PLAY_PLAYERS:-11}", "--retrieval", "http://127.0.0.1:${RETRIEVAL_PORT:-8000}", "--case-base", "${PLAY_CASE_BASE:-krislet}", "--weights", "${PLAY_WEIGHTS:-learned}", "--stats", "/data/play.json"]
    environment:
      <<: *env
      UNDERSTUDY_TOKEN: ${UNDERSTUDY_TOKEN:-}
    depends_on:
      retrieval:
        condition: service_healthy

volumes:
  postgres-data:
  understudy-data:

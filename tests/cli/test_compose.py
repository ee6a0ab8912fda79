"""docker-compose.yml and the Dockerfile: every service's command is a real CLI command with
real options; `docker compose config` accepts the file where the client has compose."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from typing import Any

import pytest
import yaml
from typer.testing import CliRunner

from tests.conftest import ROOT
from understudy.cli.main import app

COMPOSE = ROOT / "docker-compose.yml"


def _services() -> dict[str, Any]:
    services: dict[str, Any] = yaml.safe_load(COMPOSE.read_text())["services"]
    return services


def _ours() -> dict[str, list[str]]:
    """The services that run the project's image, and their commands."""
    return {name: s["command"] for name, s in _services().items() if "build" in s}


def test_the_expected_services_are_there() -> None:
    services = _services()
    assert {"postgres", "migrate", "retrieval", "trainer"} <= set(services)
    assert "healthcheck" in services["postgres"]
    assert services["migrate"]["depends_on"]["postgres"]["condition"] == "service_healthy"
    for name in ("retrieval", "trainer"):
        assert (
            services[name]["depends_on"]["migrate"]["condition"] == "service_completed_successfully"
        )
    profiles = {p for s in services.values() for p in s.get("profiles", [])}
    assert profiles == {"record", "play"}
    assert all(c[0] == "proxy" for n, c in _ours().items() if services[n].get("profiles"))


@pytest.mark.parametrize("name", sorted(_ours()))
def test_each_command_and_option_exists_in_the_cli(name: str) -> None:
    command = _ours()[name]
    words = []
    for w in command:
        if w.startswith("-"):
            break
        words.append(w)
    result = CliRunner().invoke(app, [*words, "--help"], env={"COLUMNS": "200"})
    assert result.exit_code == 0, f"{name}: `understudy {' '.join(words)}` is not a command"
    for option in (w for w in command if w.startswith("--")):
        assert re.search(rf"{re.escape(option)}\b", result.output), (
            f"{name}: `understudy {' '.join(words)}` has no option {option}"
        )


def test_the_image_runs_the_cli_and_ships_the_migrations() -> None:
    text = (ROOT / "Dockerfile").read_text()
    assert 'ENTRYPOINT ["understudy"]' in text
    for part in ("understudy", "services", "migrations", "pyproject.toml"):
        assert re.search(rf"^COPY .*\b{re.escape(part)}\b", text, re.M), part


def _compose_command() -> list[str] | None:
    """`docker compose` where the client has the plugin, else Debian's `docker-compose`."""
    docker = shutil.which("docker")
    if docker is not None:
        probe = subprocess.run([docker, "compose", "version"], capture_output=True, text=True)
        if probe.returncode == 0:
            return [docker, "compose"]
    legacy = shutil.which("docker-compose")
    return [legacy] if legacy is not None else None


def test_docker_compose_config_accepts_the_file() -> None:
    compose = _compose_command()
    if compose is None:
        pytest.skip(
            "neither `docker compose` nor `docker-compose` is installed (.ci/run "
            "installs Debian's docker-compose)"
        )
    env = {**os.environ, "UNDERSTUDY_ADMIN_TOKEN": "check"}
    for profile in ([], ["--profile", "record", "--profile", "play"]):
        r = subprocess.run(
            [*compose, "-f", str(COMPOSE), *profile, "config", "-q"],
            capture_output=True,
            text=True,
            env=env,
            cwd=ROOT,
        )
        assert r.returncode == 0, r.stderr

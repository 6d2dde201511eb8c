"""Fixtures of the app tests: the real ``gpcdrive app`` on 127.0.0.1 (a subprocess, started
once per session, bounded in time, stopped at the end) and the CLI's JSON for comparison."""

from __future__ import annotations

import json
import os
import urllib.error
import urllib.request

import pytest
from click.testing import CliRunner

from gpcdrive.app.harness import running_app
from gpcdrive.cli.main import cli

IN_CI = os.environ.get("CI", "").lower() == "true"


def missing(what: str) -> None:
    """A missing tool: FAIL under CI=true, skip on a developer machine."""
    if IN_CI:
        pytest.fail(f"{what} (required under CI=true)")
    pytest.skip(what)


@pytest.fixture(scope="session")
def app_url():
    with running_app(timeout_s=90) as app:
        yield app["url"]


def http(url: str, method: str = "GET") -> tuple[int, str, dict[str, str]]:
    """Status, body text and headers of one request (4xx/5xx included)."""
    req = urllib.request.Request(url, method=method)
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, r.read().decode(), dict(r.headers)
    except urllib.error.HTTPError as e:
        return e.code, e.read().decode(), dict(e.headers)


def cli_run(*args: str):
    """``gpcdrive *args`` in-process (click's CliRunner), stdout and stderr apart."""
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def cli_json(*args: str):
    r = cli_run(*args)
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout)

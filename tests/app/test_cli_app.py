"""``gpcdrive app`` bad input: exit 2, one ``error:`` line naming the option, before serving."""

from __future__ import annotations

import socket

from cli_assert import assert_bad_input
from click.testing import CliRunner

from gpcdrive.cli.main import cli


def _run(*args: str):
    return CliRunner().invoke(cli, ["app", "--no-browser", *args])


def test_bad_port():
    assert_bad_input(_run("--port", "70000"), "--port")


def test_missing_config(tmp_path):
    assert_bad_input(_run("--config", str(tmp_path / "nope.toml")), "--config")


def test_invalid_config(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[gpc]\nNp = 0\n")
    assert_bad_input(_run("--config", str(p)), "gpc.Np")


def test_port_in_use():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        assert_bad_input(_run("--port", str(port)), "--port")

"""The CI rule of the codegen tests: with CI=true a missing tool fails, otherwise it skips."""

import pytest
import tooling


def test_missing_tool_fails_under_ci_and_skips_locally(monkeypatch):
    monkeypatch.setattr(tooling.shutil, "which", lambda name: None)
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="qemu-system-arm.*CI=true"):
        tooling.require_tools("qemu-system-arm")
    monkeypatch.delenv("CI")
    with pytest.raises(pytest.skip.Exception, match="qemu-system-arm"):
        tooling.require_tools("qemu-system-arm")
    monkeypatch.setattr(tooling.shutil, "which", lambda name: "/usr/bin/" + name)
    monkeypatch.setenv("CI", "true")
    tooling.require_tools("qemu-system-arm")  # present: nothing happens

"""Tool requirements of the codegen tests (``from tooling import require_tools``): with
``CI=true`` a missing tool is a failure, never a skip (the brief's rule); a local run
without CI skips with the reason."""

from __future__ import annotations

import os
import shutil

import pytest


def require_tools(*tools: str) -> None:
    """Fail (CI) or skip (local) when one of ``tools`` is not on PATH."""
    missing = [t for t in tools if shutil.which(t) is None]
    if not missing:
        return
    msg = (f"missing tool(s) {', '.join(missing)} (Debian: gcc, gcc-arm-none-eabi, "
           "libnewlib-arm-none-eabi, qemu-system-arm; `bash scripts/test.sh` installs them)")
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(msg + " — CI=true: a missing toolchain is a failure")
    pytest.skip(msg)

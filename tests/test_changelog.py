"""The version is said once per place and the changelog has a section for it (#12 §5)."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import gpcdrive

ROOT = Path(__file__).resolve().parents[1]


def test_pyproject_version_is_the_package_version():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text("utf-8"))["project"]
    assert project["version"] == gpcdrive.__version__


def test_the_changelog_has_a_section_per_version_newest_first():
    text = (ROOT / "CHANGELOG.md").read_text("utf-8")
    versions = re.findall(r"^## \[(\d+\.\d+\.\d+)\]", text, flags=re.M)
    assert versions and versions[0] == gpcdrive.__version__, versions
    key = [tuple(int(x) for x in v.split(".")) for v in versions]
    assert key == sorted(key, reverse=True), versions
    # every version section says what changed under Keep a Changelog headings, and every
    # version has its link reference at the end
    for v in versions:
        body = text.split(f"## [{v}]", 1)[1].split("\n## [", 1)[0]
        assert re.search(r"^### (Added|Changed|Fixed|Removed|Deprecated|Security)$", body,
                         flags=re.M), v
        assert re.search(rf"^\[{re.escape(v)}\]: ", text, flags=re.M), v

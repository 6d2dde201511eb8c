"""The documentation builds with warnings as errors (a broken reference fails the build)."""

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_mkdocs_build_strict(tmp_path):
    # mkdocs and mkdocstrings come with the test extra; a missing one is a failure, not a skip
    mkdocs = shutil.which("mkdocs") or str(Path(sys.executable).with_name("mkdocs"))
    r = subprocess.run([mkdocs, "build", "--strict", "-q", "-f", str(ROOT / "mkdocs.yml"),
                        "-d", str(tmp_path / "site")], capture_output=True, text=True,
                       timeout=300, env={"NO_MKDOCS_2_WARNING": "1", "PATH": "/usr/bin:/bin"})
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / "site" / "index.html").is_file()
    # the API reference of the public API: one rendered page each, with docstring content
    for page, name in (("plant", "discretize"), ("design", "design_gpc"),
                       ("control", "RSTController"), ("simulation", "Scenario"),
                       ("analysis", "sensitivities"), ("codegen", "generate_c"),
                       ("tune", "TuneProblem"), ("ident", "identify"),
                       ("exec", "LocalExecutor"), ("errors", "ParameterError")):
        html = (tmp_path / "site" / "api" / page / "index.html").read_text("utf-8")
        assert name in html and "Parameters" in html, page


def test_every_docs_page_is_in_the_nav():
    # strict mode only warns about omitted pages if validation says so: check it directly too
    nav = (ROOT / "mkdocs.yml").read_text("utf-8")
    pages = sorted(p.relative_to(ROOT / "docs").as_posix() for p in (ROOT / "docs").rglob("*.md"))
    assert pages and [p for p in pages if f" {p}" not in nav] == []

"""The page in a real browser: Playwright driving the system's headless Chromium.

Expected value: max |z| for N_p = 300 from ``gpcdrive design --json --set gpc.Np=300`` (the CLI),
formatted as the page formats it (6 decimals). Under CI=true a missing Playwright or Chromium
is a failure, elsewhere a skip.
"""

from __future__ import annotations

import shutil
import urllib.parse
from pathlib import Path

import pytest

from gpcdrive import config
from gpcdrive.app.harness import chromium_path, launch_chromium

from .conftest import cli_json, cli_run, missing

ARTIFACTS = Path(__file__).resolve().parents[1] / "artifacts"
PLOTS = ("plot-speed", "plot-torque", "plot-current", "plot-poles", "plot-bode")


@pytest.fixture(scope="module")
def browser():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        missing("playwright (python) is not installed")
    if chromium_path() is None:
        missing("Chromium not found at /usr/bin/chromium (Debian package chromium)")
    with sync_playwright() as p:
        b = launch_chromium(p)
        yield b
        b.close()


def _renders(page) -> int:
    return page.evaluate("() => window.gpcApp.renders")


def _wait_render(page, before: int) -> None:
    page.wait_for_function(f"() => window.gpcApp.renders > {before}", timeout=30_000)


def test_page_designs_np300_like_the_cli(browser, app_url, tmp_path):
    host = urllib.parse.urlsplit(app_url).netloc
    requests, foreign, console_errors = [], [], []
    ctx = browser.new_context(viewport={"width": 1600, "height": 1000})

    def route(r):
        if urllib.parse.urlsplit(r.request.url).netloc != host:
            foreign.append(r.request.url)
            return r.abort()
        return r.continue_()

    ctx.route("**/*", route)
    page = ctx.new_page()
    page.on("request", lambda r: requests.append(r.url))
    page.on("console", lambda m: console_errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: console_errors.append(str(e)))
    page.goto(app_url)
    page.wait_for_function("() => window.gpcApp && window.gpcApp.renders >= 1",
                           timeout=30_000)

    # the controls carry the config schema's ranges and units
    np_row = page.locator('.ctl[data-for="gpc.Np"]')
    assert config.SCHEMA["gpc"]["Np"].allowed() in np_row.inner_text()
    for key in ("gpc.Np", "gpc.Nu", "gpc.lam", "gpc.delta", "gpc.tau", "gpc.T_order",
                "gpc.N1", "plant.J_drive", "plant.J_load", "plant.c_T", "plant.d_T",
                "plant.backlash_deg", "sim.J_load_ratio"):
        assert page.locator(f'[data-key="{key}"]').count() == 1, key

    expected = f'{cli_json("design", "--json", "--set", "gpc.Np=300")["max_pole_magnitude"]:.6f}'
    default = f'{cli_json("design", "--json")["max_pole_magnitude"]:.6f}'
    assert expected != default  # the change is visible
    before = _renders(page)
    page.fill('[data-key="gpc.Np"]', "300")
    _wait_render(page, before)
    page.wait_for_function(
        "e => document.querySelector('[data-testid=max-pole-magnitude]').textContent === e",
        arg=expected, timeout=30_000)
    assert page.text_content('[data-testid="max-pole-magnitude"]') == expected

    # every plot received data: the step response carries the whole run (3 speed curves of
    # t_end * fs + 1 samples), the pole map the band of analysis.ratio_points sets
    c = config.load(overrides=["gpc.Np=300"])
    n = round(c["sim"]["t_end"] * c["control"]["fs"]) + 1
    pts = {p: int(page.get_attribute(f"#{p}", "data-points") or 0) for p in PLOTS}
    assert pts["plot-speed"] == 3 * n and pts["plot-torque"] == n == pts["plot-current"]
    n_poles = len(cli_json("design", "--json", "--set", "gpc.Np=300")["closed_loop_poles"])
    assert pts["plot-poles"] == n_poles * (c["analysis"]["ratio_points"] + 1)
    assert pts["plot-bode"] == 3 * 400

    # PI overlay adds the PI run to the three step plots
    before = _renders(page)
    page.check("#opt-pi")
    _wait_render(page, before)
    assert int(page.get_attribute("#plot-speed", "data-series")) == 4

    assert console_errors == []  # none in normal use
    # bad input: the CLI's one-line message, the control marked (the HTTP 400 of the API is
    # logged by Chromium itself as one failed resource load: the only console error allowed)
    page.fill('[data-key="gpc.tau"]', "1.5")
    page.wait_for_function("() => document.getElementById('status').dataset.state === 'error'",
                           timeout=30_000)
    err = cli_run("design", "--set", "gpc.tau=1.5").stderr.strip()
    assert page.text_content("#status") == err
    assert "invalid" in page.get_attribute('.ctl[data-for="gpc.tau"]', "class")
    page.fill('[data-key="gpc.tau"]', "0.97")
    page.wait_for_function("() => document.getElementById('status').dataset.state === 'ok'",
                           timeout=30_000)

    # export TOML shows the configuration with the change
    page.click("#btn-toml")
    page.wait_for_function(
        "() => document.getElementById('export-text').textContent.includes('Np = 300')",
        timeout=30_000)
    page.click("#export-close")

    shot = tmp_path / "app.png"
    page.screenshot(path=str(shot), full_page=True)
    ARTIFACTS.mkdir(exist_ok=True)
    shutil.copy(shot, ARTIFACTS / "app.png")
    print(f"screenshot: {ARTIFACTS / 'app.png'}")

    # reset brings the preset back
    page.click("#btn-reset")
    page.wait_for_function(
        "e => document.querySelector('[data-testid=max-pole-magnitude]').textContent === e",
        arg=default, timeout=30_000)

    assert console_errors == [
        "Failed to load resource: the server responded with a status of 400 (Bad Request)"]
    assert foreign == []
    assert requests and all(urllib.parse.urlsplit(u).netloc == host for u in requests)
    ctx.close()

"""The compare report renders in headless Chromium: screenshot not blank, tables and images shown,
no console messages.

Chromium is installed by ``.ci/run``. Without it the test fails when ``CI`` is set and is
skipped otherwise. Image decoding is checked on a *copy* of the report with a small probe
script appended (the report itself has no script): after the load event it records how many
images decoded to a non-zero size and how many table rows there are.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from flatbrake.experiments.compare import compare, serial_runner
from flatbrake.experiments.suite import Suite
from flatbrake.io.scenario import load_scenario
from flatbrake.report.compare_files import write_comparison

SCENARIOS = ("r13h-adhesion-dry", "r13h-adhesion-wet")
CONTROLLERS = ("full", "constant")
WINDOW = (1280, 2000)
TIMEOUT_S = 90

PROBE = """<script>window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var probe = document.createElement('pre');
  probe.id = 'probe';
  probe.textContent = JSON.stringify({
    images: imgs.length,
    decoded: imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length,
    shown: imgs.filter(function (i) { return i.getBoundingClientRect().width > 100; }).length,
    tables: document.querySelectorAll('table.metrics').length,
    rows: document.querySelectorAll('table.metrics tbody tr').length
  });
  document.body.appendChild(probe);
});</script>"""


def _chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None and Path("/usr/bin/chromium").exists():
        exe = "/usr/bin/chromium"
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("headless Chromium is required in CI (installed by .ci/run) but was not found")
        pytest.skip("chromium not installed")
    return exe


def _run(exe: str, tmp: Path, url: str, *extra: str) -> subprocess.CompletedProcess[str]:
    profile = tmp / f"profile-{len(list(tmp.glob('profile-*')))}"
    cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           f"--user-data-dir={profile}", "--enable-logging=stderr", "--v=0", *extra, url]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc


def _console(stderr: str) -> list[str]:
    # Chromium logs every console message (errors included) as ":CONSOLE(...)" / ":CONSOLE:..." lines
    return [ln for ln in stderr.splitlines() if ":CONSOLE" in ln]


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    suite = Suite("browser", tuple(load_scenario(n) for n in SCENARIOS))
    cmp = compare(suite, CONTROLLERS, runner=serial_runner)
    assert not cmp.errors, [o.error for o in cmp.errors]
    out = write_comparison(cmp, tmp_path_factory.mktemp("browser") / "cmp")
    return out / "report.html"


def test_report_renders_in_headless_chromium(report: Path, tmp_path: Path) -> None:
    exe = _chromium()
    from matplotlib.image import imread

    shot = tmp_path / "shot.png"
    proc = _run(exe, tmp_path, report.as_uri(), f"--screenshot={shot}",
                f"--window-size={WINDOW[0]},{WINDOW[1]}")
    assert _console(proc.stderr) == []
    img = imread(shot)                                  # floats in [0, 1], (h, w, channels)
    assert img.shape[:2] == (WINDOW[1], WINDOW[0])
    grey = img[..., :3].mean(axis=2)
    assert grey.std() > 0.05                            # not one flat colour
    assert np.mean(grey < 0.9) > 0.05                   # ink: header bar, text, tables, plots
    assert len(np.unique((img[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 50
    shutil.copy(shot, report.parent / "screenshot.png")  # kept next to the report for a look

    dom = _run(exe, tmp_path, report.as_uri(), "--dump-dom")
    assert _console(dom.stderr) == []
    assert len(re.findall(r"<table class=\"metrics", dom.stdout)) == 1 + len(SCENARIOS)
    assert len(re.findall(r"<img [^>]*src=\"data:image/png;base64,", dom.stdout)) == 2 + len(SCENARIOS)
    for name in SCENARIOS:
        assert f'id="sc-{name}"' in dom.stdout


def test_report_images_decode_and_tables_fill(report: Path, tmp_path: Path) -> None:
    exe = _chromium()
    probed = tmp_path / "probe.html"
    text = report.read_text(encoding="utf-8")
    probed.write_text(text.replace("</body>", PROBE + "</body>"), encoding="utf-8")
    proc = _run(exe, tmp_path, probed.as_uri(), "--dump-dom", f"--window-size={WINDOW[0]},{WINDOW[1]}")
    assert _console(proc.stderr) == []
    m = re.search(r'<pre id="probe">(.*?)</pre>', proc.stdout, re.S)
    assert m, "probe did not run"
    probe = json.loads(m.group(1).replace("&quot;", '"'))
    n_img = 2 + len(SCENARIOS)
    assert probe == {"images": n_img, "decoded": n_img, "shown": n_img, "tables": 1 + len(SCENARIOS),
                     "rows": len(SCENARIOS) + len(SCENARIOS) * (len(CONTROLLERS) + 1)}

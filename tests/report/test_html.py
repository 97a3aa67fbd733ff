"""The self-contained HTML report: no external references, embedded images, the tables, escaping.

The comparisons here are built by hand from closed-form constant-deceleration stops (no
simulation), so every number in the page is known exactly.
"""

from __future__ import annotations

import base64
import re
from html.parser import HTMLParser

import numpy as np
import pytest

import flatbrake
from flatbrake.experiments.compare import IDEAL, Comparison, RunOutcome, SeriesBundle
from flatbrake.experiments.suite import Suite
from flatbrake.io.scenario import load_scenario
from flatbrake.report.html import render_report
from flatbrake.report.tables import TABLE_METRICS
from flatbrake.sim.result import FIRST_COLUMNS

V0 = 50 / 3.6
VOID = {"meta", "img", "br", "hr", "link", "input"}


def stop_bundle(decel: float, n: int = 200) -> SeriesBundle:
    """Exact constant-deceleration stop from V0: x = V0 t - a t^2/2."""
    t = np.linspace(0.0, V0 / decel, n)
    vx = V0 - decel * t
    cols = {c: np.zeros(n) for c in FIRST_COLUMNS}
    cols.update(t=t, x=V0 * t - 0.5 * decel * t**2, vx=vx, wheel_speed=0.9 * vx, omega=0.9 * vx / 0.31,
                slip=np.full(n, 0.1), brake_torque=np.full(n, 1000.0), decel=np.full(n, decel),
                decel_request=np.full(n, decel))
    return SeriesBundle(tuple(cols), np.column_stack(list(cols.values())))


def stop_summary(decel: float, d_ideal: float) -> dict:
    d = V0**2 / (2 * decel)
    return {"stopped": True, "stop_reason": "standstill", "stopping_distance_m": d,
            "ideal_stopping_distance_m": d_ideal, "distance_ratio": d / d_ideal,
            "adhesion_utilisation": decel / 9.0,
            "wheel_lock_time_s": 0.0, "torque_tv_nm_per_s": 10.0 * decel, "mfdd_m_s2": decel, "max_slip": 0.1}


@pytest.fixture(scope="module")
def cmp() -> Comparison:
    dry = load_scenario("r13h-adhesion-dry").replace(description="dry <b>bold</b> & co")
    wet = load_scenario("r13h-adhesion-wet")
    d_dry, d_wet = V0**2 / (2 * 9.0), V0**2 / (2 * 6.0)
    outcomes = (
        RunOutcome(dry.name, "slow", stop_summary(6.0, d_dry), stop_bundle(6.0)),
        RunOutcome(dry.name, "fast", stop_summary(8.0, d_dry), stop_bundle(8.0)),
        RunOutcome(wet.name, "slow", stop_summary(5.0, d_wet), stop_bundle(5.0)),
        RunOutcome(wet.name, "fast", error="ScenarioError: <broken> plant"),
    )
    return Comparison(Suite("hand", (dry, wet)), ("slow", "fast"), outcomes)


@pytest.fixture(scope="module")
def page(cmp: Comparison) -> str:
    return render_report(cmp, date="2026-01-02 03:04 UTC")


class _Collect(HTMLParser):
    """Tags, attributes, table cells (with classes), and a balance check of non-void tags."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.stack: list[str] = []
        self.attrs: list[tuple[str, dict]] = []
        self.tables: list[list[list[tuple[str, str]]]] = []
        self._cell: list[str] | None = None
        self._cls = ""
        self.text: list[str] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.attrs.append((tag, a))
        if tag not in VOID:
            self.stack.append(tag)
        if tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell, self._cls = [], a.get("class", "") or ""

    def handle_endtag(self, tag):
        assert self.stack and self.stack[-1] == tag, f"unbalanced </{tag}> after {self.stack[-3:]}"
        self.stack.pop()
        if tag in ("td", "th") and self._cell is not None:
            self.tables[-1][-1].append(("".join(self._cell).strip(), self._cls))
            self._cell = None

    def handle_data(self, data):
        self.text.append(data)
        if self._cell is not None:
            self._cell.append(data)


@pytest.fixture(scope="module")
def parsed(page: str) -> _Collect:
    p = _Collect()
    p.feed(page)
    p.close()
    assert p.stack == [], f"unclosed tags {p.stack}"
    return p


def test_no_external_references(page: str, parsed: _Collect) -> None:
    assert not re.search(r"""(?:src|href)\s*=\s*["']?\s*(?:https?:)?//""", page, re.I)
    for tag, a in parsed.attrs:
        if "src" in a:
            assert a["src"].startswith("data:image/png;base64,"), tag
        if "href" in a:
            assert a["href"].startswith("#"), a["href"]
    assert "<script" not in page.lower() and "<link" not in page.lower()
    assert "@import" not in page and "url(" not in page


def test_images_are_embedded_pngs(parsed: _Collect) -> None:
    imgs = [a for tag, a in parsed.attrs if tag == "img"]
    # two bar charts + one figure per scenario with at least one successful run
    assert len(imgs) == 2 + 2
    for a in imgs:
        raw = base64.b64decode(a["src"].split(",", 1)[1], validate=True)
        assert raw[:8] == b"\x89PNG\r\n\x1a\n"
        w, h = int.from_bytes(raw[16:20], "big"), int.from_bytes(raw[20:24], "big")
        assert w > 300 and h > 150
        assert a["alt"]


def test_anchors_resolve(parsed: _Collect) -> None:
    ids = {a["id"] for _, a in parsed.attrs if "id" in a}
    hrefs = {a["href"][1:] for _, a in parsed.attrs if "href" in a}
    assert hrefs and hrefs <= ids


def test_tables(parsed: _Collect, cmp: Comparison) -> None:
    overview, *per_scenario = [t for t in parsed.tables if t and t[0][0][0] in ("scenario", "controller")]
    assert len(per_scenario) == 2
    # overview: ratio per scenario x controller, the faster stop marked best
    assert [c[0] for c in overview[0]] == ["scenario", "slow", "fast", f"{IDEAL} d_ideal (m)"]
    dry_row = overview[1]
    assert dry_row[1][0] == f"{9.0 / 6.0:.3f}" and dry_row[2][0] == f"{9.0 / 8.0:.3f}"
    assert "best" in dry_row[2][1] and "best" not in dry_row[1][1]
    assert dry_row[3][0] == f"{V0**2 / 18.0:.2f}"
    # per scenario: header, one row per controller, the ideal line
    dry = per_scenario[0]
    assert [c[0] for c in dry[0]] == ["controller", *(m.label for m in TABLE_METRICS), "note"]
    assert [r[0][0] for r in dry[1:]] == ["slow", "fast", IDEAL]
    col = {m.key: i + 1 for i, m in enumerate(TABLE_METRICS)}
    slow, fast, ideal = dry[1:]
    assert fast[col["stopping_distance_m"]][0] == f"{V0**2 / 16.0:.2f}"
    assert "best" in fast[col["stopping_distance_m"]][1] and "best" not in slow[col["stopping_distance_m"]][1]
    assert "best" in fast[col["mfdd_m_s2"]][1]            # larger MFDD is better
    assert "best" not in fast[col["wheel_lock_time_s"]][1]   # all tie at 0: nothing marked
    assert "best" not in fast[col["max_slip"]][1]            # not ranked
    assert ideal[col["stopping_distance_m"]][0] == f"{V0**2 / 18.0:.2f}"
    assert ideal[col["distance_ratio"]][0] == "1.000"


def test_implausible_ratio_is_struck_not_best(cmp: Comparison) -> None:
    outs = (*cmp.outcomes[:1],
            RunOutcome(cmp.outcomes[1].scenario, "fast", {**cmp.outcomes[1].summary, "distance_ratio": 0.5}),
            *cmp.outcomes[2:])
    page = render_report(Comparison(cmp.suite, cmp.controllers, outs), figures=False)
    p = _Collect()
    p.feed(page)
    dry_row = p.tables[1][1]
    assert "implausible" in dry_row[2][1] and "best" not in dry_row[2][1]
    assert dry_row[1][1] == "num"        # the only plausible value: nothing to rank against


def test_error_row_and_section(page: str, parsed: _Collect) -> None:
    wet = [t for t in parsed.tables if t and t[0][0][0] == "controller"][1]
    fast = wet[2]
    assert fast[0][0] == "fast" and fast[1][0] == "-"
    assert fast[-1][0] == "ScenarioError: <broken> plant"
    assert 'class="failed"' in page
    assert 'id="errors"' in page and "&lt;broken&gt;" in page and "<broken>" not in page


def test_header_and_escaping(page: str, parsed: _Collect) -> None:
    text = " ".join(parsed.text)
    assert flatbrake.__version__ in text and "2026-01-02 03:04 UTC" in text
    assert "hand (2 scenarios" in text and "slow, fast" in text
    assert "initial speed 50 km/h" in text and "steps 0.0001 s plant / 0.001 s control" in text
    assert "dry &lt;b&gt;bold&lt;/b&gt; &amp; co" in page and "<b>bold</b>" not in page


def test_tables_only_is_fast_and_has_no_images(cmp: Comparison) -> None:
    page = render_report(cmp, figures=False)
    assert "<img" not in page and page.count('class="metrics') == 3
    assert re.search(r"\d{4}-\d{2}-\d{2} \d{2}:\d{2} UTC", page)

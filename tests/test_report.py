"""The lift-plan document (laydown_opt.report): verdict first and true, every check with
its unit, every figure embedded and decodable; checked with html.parser always and in a
real browser (headless Chromium) when one is installed."""

from __future__ import annotations

import base64
import io
import math
import re
import shutil
import subprocess
from dataclasses import replace
from html.parser import HTMLParser
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image

from laydown_opt import SolverOptions, plan_laydown
from laydown_opt.config import Ground, load_task
from laydown_opt.report import format_margin, render_lift_plan, write_lift_plan
from laydown_opt.verify import WorstMargin

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def task():
    return load_task(ROOT / "examples" / "ingot.toml")


@pytest.fixture(scope="module")
def run(task):
    from laydown_opt.drive.smoothing import smooth
    from laydown_opt.verify import verify

    plan = plan_laydown(task, SolverOptions(n_intervals=30))
    assert plan.success, plan.message
    prof = smooth(plan, 20.0)
    verify(prof, task)
    assert prof.verified
    return plan, prof


def _png(w, h, color):
    buf = io.BytesIO()
    Image.new("RGB", (w, h), color).save(buf, format="PNG")
    return buf.getvalue()


def _gif(w, h, n):
    buf = io.BytesIO()
    frames = [Image.new("P", (w, h), i) for i in range(n)]
    frames[0].save(buf, format="GIF", save_all=True, append_images=frames[1:], duration=80)
    return buf.getvalue()


FIGS = {"plan_motors.png": _png(40, 30, "red"), "plan_forces.png": _png(25, 50, "blue"),
        "laydown.gif": _gif(16, 12, 3)}


class _Doc(HTMLParser):
    """Text of the body in order, and every <img>."""

    def __init__(self):
        super().__init__()
        self.texts, self.imgs, self._in_body, self._skip = [], [], False, 0

    def handle_starttag(self, tag, attrs):
        if tag == "body":
            self._in_body = True
        if tag in ("style", "script", "title"):
            self._skip += 1
        if tag == "img":
            self.imgs.append(dict(attrs))

    def handle_endtag(self, tag):
        if tag in ("style", "script", "title"):
            self._skip -= 1

    def handle_data(self, data):
        if self._in_body and not self._skip and data.strip():
            self.texts.append(data.strip())


def _parse(html):
    p = _Doc()
    p.feed(html)
    return p


def _decode(src):
    m = re.fullmatch(r"data:(image/\w+);base64,([A-Za-z0-9+/=]+)", src)
    assert m, src[:60]
    return m.group(1), base64.b64decode(m.group(2), validate=True)


# ----------------------------------------------------------------- pure Python, always
def test_html_has_the_verdict_first_and_every_figure_embedded_and_decodable(task, run):
    plan, prof = run
    doc = render_lift_plan(task, plan, prof, figures=FIGS)
    p = _parse(doc.html)
    assert p.texts[0] == doc.verdict.line and p.texts[0].startswith("RELEASED")
    assert doc.markdown.splitlines()[0] == f"**{doc.verdict.line}**"
    assert len(p.imgs) == len(FIGS)
    for img in p.imgs:
        mime, data = _decode(img["src"])
        name = img["data-name"]
        assert data == FIGS[name]  # the bytes given, unchanged
        with Image.open(io.BytesIO(data)) as im:
            assert im.format == mime.split("/")[1].upper()
            assert im.size == Image.open(io.BytesIO(FIGS[name])).size
    for n in FIGS:
        assert f"![{n}]({n})" in doc.markdown
    # the sections a supervisor signs, in order
    order = [doc.html.index(h) for h in ("<h2>Payload</h2>", "<h2>Crane</h2>",
                                         "<h2>Rigging</h2>", "<h2>Ground</h2>",
                                         "<h2>Plan</h2>", "<h2>Checks</h2>",
                                         "<h2>Figures</h2>", "<h2>Sign-off</h2>")]
    assert order == sorted(order)


def test_task_data_and_plan_numbers_with_units(task, run):
    plan, prof = run
    t2 = replace(task, crane=replace(task.crane, rated_capacity=2.0e5, dynamic_factor=1.2),
                 ground=Ground(3.0e5, 0.5))
    md = render_lift_plan(t2, plan, prof).markdown
    assert "| mass | 8400 kg (82.4 kN) |" in md
    assert "| rated capacity | 200 kN (20387 kg) |" in md
    assert "| allowable pivot force | 150 kN |" in md  # 300 kPa x 0.5 m^2
    assert f"| plan duration | {plan.duration:.3f} s |" in md
    assert f"| kinematic lower bound | {plan.lower_bound:.3f} s" in md
    cap = [r for r in render_lift_plan(t2, plan, prof).rows if r.name == "capacity"][0]
    peak = 1.2 * max(prof.T)  # the profile's own nominal forces (one scenario)
    assert cap.status == "passed" and cap.value == f"{peak / 1e3:.4g} kN"
    assert cap.margin == f"{(2.0e5 - peak) / 1e3:+.4g} kN"


def test_a_failed_check_makes_the_verdict_not_released(task, run):
    plan, prof = run
    tight = replace(task, ground=Ground(1.0e4, 0.5))  # 5 kN allowable: far too little
    doc = render_lift_plan(tight, plan, prof)
    assert not doc.verdict.released
    first = doc.markdown.splitlines()[0]
    assert first.startswith("**NOT RELEASED") and "ground_bearing failed" in first
    assert "SHORT by" in first
    assert _parse(doc.html).texts[0].startswith("NOT RELEASED")
    assert "<title>Lift plan ingot: NOT RELEASED</title>" in doc.html
    # a failed compliant execution too, whatever the replay says
    ex = SimpleNamespace(passed=False, success=True, message="", metrics={
        "slip_distance_m": 0.0032, "lifted": False, "lift_height_m": 0.0,
        "first_lift_t_s": float("nan"), "peak_tension_N": 6e4, "slack": False,
        "first_slack_t_s": float("nan")})
    doc = render_lift_plan(task, plan, prof, execution=ex)
    assert not doc.verdict.released
    assert "compliant execution: execution_slip failed (3.200 mm)" in doc.verdict.line
    # the gate's own refusal is the first reason
    doc = render_lift_plan(task, plan, prof, released=False, reason="Monte Carlo risk 12 %")
    assert doc.verdict.line.startswith("NOT RELEASED: Monte Carlo risk 12 %")


def test_monte_carlo_row_uses_the_upper_confidence_bound(task, run):
    from scipy.stats import beta

    from laydown_opt.execution.check import clopper_pearson_upper

    plan, prof = run
    # 2 of 50 failed: p = 4 %; the one-sided Clopper-Pearson 95 % upper bound (the release
    # gate's statistic) is the 0.95 quantile of Beta(k + 1, n - k): about 12.2 %
    n, k = 50, 2
    hi = float(beta.ppf(0.95, k + 1, n - k))
    mc = SimpleNamespace(fraction=k / n, n=n, n_failed=k,
                         upper_bound=lambda c=0.95, mode=None: clopper_pearson_upper(k, n, c))
    rows = {r.name: r for r in render_lift_plan(task, plan, prof, monte_carlo=mc,
                                                monte_carlo_max_risk=0.10).rows}
    assert rows["monte_carlo"].status == "failed"  # 4 % observed, but the bound is 12.2 %
    assert f"{100 * hi:.1f} %" in rows["monte_carlo"].margin
    rows = {r.name: r for r in render_lift_plan(task, plan, prof, monte_carlo=mc,
                                                monte_carlo_max_risk=0.15).rows}
    assert rows["monte_carlo"].status == "passed"
    rows = {r.name: r for r in render_lift_plan(task, plan, prof, monte_carlo=mc).rows}
    assert rows["monte_carlo"].status == "info"


def test_stop_margins_say_unsafe_in_meaningful_units():
    assert format_margin(-1.6e6, "m g").startswith("UNSAFE by more than 1 m g")
    assert "e+06" not in format_margin(-1.6e6, "m g") and "1600000" not in format_margin(
        -1.6e6, "m g")
    # 0.25 m g of an 8400 kg payload: 20.6 kN
    assert format_margin(-0.25, "m g", 8400.0) == "UNSAFE by 0.2500 m g (20.6 kN)"
    assert format_margin(0.1, "m g", 8400.0) == "+0.1000 m g (8.24 kN)"
    assert format_margin(-math.radians(1.5), "rad") == "UNSAFE by 1.500 deg"
    assert format_margin(-0.02, "fraction of limit") == "EXCEEDED by 2.00 % of the limit"


def test_robust_plan_names_the_binding_scenario(task):
    from laydown_opt.config import Payload

    p = Payload(8400.0, 10.0, 0.6, mu_static_range=(0.5, 0.7), com_distance_range=(4.5, 5.5))
    t2 = replace(task, payload=p)
    scen = p.scenarios()
    k = [i for i, s in enumerate(scen) if s.mu_static == 0.5 and s.com_distance == 4.5][0]
    ver = SimpleNamespace(worst={"slip": WorstMargin("slip", 0.01, 3.0, 0.3, "m g", k),
                                 "pivot": WorstMargin("pivot", 0.2, 4.0, 0.4, "m g", 0)},
                          failed=[], boundary={}, stop_worst={}, unsafe_stops=[],
                          require_safe_stops=False)
    plan = SimpleNamespace(status=SimpleNamespace(value="converged"), message="ok",
                           duration=40.0, lower_bound=35.0,
                           active_constraints=lambda: ["slip"])
    prof = SimpleNamespace(duration=40.1, control_rate_hz=100.0, info={}, verification=ver)
    doc = render_lift_plan(t2, plan, prof, verification=ver, checks=[])
    assert (f"| binding: slip | binds for scenario {k + 1} of 4: mu_static = 0.5, centre of "
            "mass 4.5 m from O |") in doc.markdown
    assert "| tightest force margin | slip +0.0100 m g" in doc.markdown


def test_missing_parts_are_reported_not_invented(task):
    doc = render_lift_plan(task)
    assert doc.verdict.line == "NOT RELEASED: no motor profile was made"
    assert "| plan | not made |" in doc.markdown
    assert "not run" in doc.markdown and "<img" not in doc.html


def test_write_lift_plan_writes_both_files(task, run, tmp_path):
    plan, prof = run
    out = write_lift_plan(tmp_path, task, plan, prof, figures=FIGS)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.html", "report.md"]
    assert (tmp_path / "report.md").read_text() == out["document"].markdown


# ----------------------------------------------------------------- a real browser
def _browser():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


_PROBE = """<script>window.addEventListener('load', () => {
  const im = [...document.images];
  const b = document.body, v = document.getElementById('verdict');
  b.setAttribute('data-decoded', im.filter(i => i.complete && i.naturalWidth > 0).length);
  b.setAttribute('data-sizes', im.map(i => i.naturalWidth + 'x' + i.naturalHeight).join(','));
  const tops = [...b.querySelectorAll('h1,h2,p,table,figure')]
      .map(e => e.getBoundingClientRect().top);
  b.setAttribute('data-verdict-first', tops.every(t => t > v.getBoundingClientRect().top));
  b.setAttribute('data-verdict-text', v.innerText);
});</script>"""


@pytest.mark.slow
@pytest.mark.skipif(_browser() is None, reason="no Chromium/Chrome on this machine "
                    "(apt-get install chromium): the html.parser test above still runs")
def test_report_opens_in_a_real_browser(task, run, tmp_path):
    plan, prof = run
    out = write_lift_plan(tmp_path, task, plan, prof, figures=FIGS)
    page = tmp_path / "probe.html"
    page.write_text(out["document"].html.replace("</body>", _PROBE + "</body>"))
    res = subprocess.run([_browser(), "--headless", "--no-sandbox", "--disable-gpu",
                          "--virtual-time-budget=5000", "--dump-dom", page.as_uri()],
                         capture_output=True, text=True, timeout=120)
    dom = res.stdout
    assert "<body" in dom, res.stderr[-2000:]
    attrs = dict(re.findall(r'data-([a-z-]+)="([^"]*)"', dom.split("<body", 1)[1]
                            .split(">", 1)[0]))
    assert attrs["decoded"] == str(len(FIGS))  # every image decoded by the browser
    sizes = sorted(attrs["sizes"].split(","))
    want = sorted(f"{Image.open(io.BytesIO(b)).size[0]}x{Image.open(io.BytesIO(b)).size[1]}"
                  for b in FIGS.values())
    assert sizes == want
    assert attrs["verdict-first"] == "true"
    assert attrs["verdict-text"].startswith("RELEASED")
    assert np.isfinite(plan.duration)


def test_monte_carlo_row_uses_the_gates_bound_so_report_and_gate_agree():
    # 0 failures in 20 draws: the gate's one-sided Clopper-Pearson 95 % bound is
    # 1 - 0.05^(1/20) = 13.91 % <= 15 % (released); the report must say PASSED with the same
    # number (a two-sided/Wilson bound of 16.1 % once headed a released plan "NOT RELEASED")
    from laydown_opt.execution.check import clopper_pearson_upper
    from laydown_opt.report import PASSED, _execution_rows

    class MC:
        n, n_failed, fraction = 20, 0, 0.0

        def upper_bound(self, confidence=0.95, mode=None):
            return clopper_pearson_upper(self.n_failed, self.n, confidence)

    closed = 1.0 - 0.05 ** (1 / 20)
    assert abs(clopper_pearson_upper(0, 20, 0.95) - closed) < 1e-12
    row = [r for r in _execution_rows(None, MC(), 0.15, 0.95) if r.name == "monte_carlo"][0]
    assert row.status == PASSED
    assert f"{100 * closed:.1f} %" in row.margin

"""The design-review report (``--report DIR``, :mod:`chute.review`): one self-contained
HTML page whose every figure and table is present and whose every number is the JSON's,
its figures beside it as PNG and SVG, and (slow) the page as a real browser draws it."""

from __future__ import annotations

import base64
import contextlib
import io
import json
import os
import shutil
import subprocess
import xml.etree.ElementTree as ET
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import pytest

from chute.cli import main

PNG = b"\x89PNG\r\n\x1a\n"


class Parsed(HTMLParser):
    """The report's tables, figures, images and numbered cells (with their shown text)."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: list[str] = []
        self.figures: list[str] = []
        self.images: list[str] = []
        self.cells: list[dict[str, str]] = []
        self._cell: dict[str, str] | None = None
        self.external: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = {k: v or "" for k, v in attrs}
        if tag == "table":
            self.tables.append(a.get("data-table", ""))
        elif tag == "figure":
            self.figures.append(a.get("data-figure", ""))
        elif tag == "img":
            self.images.append(a.get("src", ""))
        elif tag in ("link", "script") and (a.get("href") or a.get("src")):
            self.external.append(a.get("href") or a.get("src") or "")
        elif tag == "td" and "data-key" in a:
            self._cell = {"key": a["data-key"], "value": a["data-value"], "text": ""}

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            self._cell["text"] += data

    def handle_endtag(self, tag: str) -> None:
        if tag == "td" and self._cell is not None:
            self.cells.append(self._cell)
            self._cell = None


def lookup(record: Any, key: str) -> Any:
    for part in key.split("/"):
        record = record[int(part)] if isinstance(record, list) else record[part]
    return record


def parse(page: Path) -> Parsed:
    p = Parsed()
    p.feed(page.read_text(encoding="utf-8"))
    return p


def check_page(page: Path, record: dict[str, Any], tables: set[str], figures: set[str]
               ) -> Parsed:
    """Every expected table and figure present, every image an embedded PNG, nothing
    fetched from elsewhere, every number the JSON's (exactly, and as shown to 6 digits)."""
    p = parse(page)
    assert tables <= set(p.tables), tables - set(p.tables)
    assert figures <= set(p.figures), figures - set(p.figures)
    assert len(p.images) == len(p.figures) and not p.external
    for src in p.images:
        head, _, data = src.partition(",")
        assert head == "data:image/png;base64" and base64.b64decode(data)[:8] == PNG
    assert len(p.cells) > 20
    for c in p.cells:
        want = lookup(record, c["key"])
        assert float(c["value"]) == float(want), c
        assert float(c["text"]) == pytest.approx(float(want), rel=5e-6, abs=1e-300), c
    for name in p.figures:  # each figure beside the page as PNG and SVG
        assert (page.parent / f"{name}.png").read_bytes()[:8] == PNG
        assert ET.parse(page.parent / f"{name}.svg").getroot().tag.endswith("svg")
    return p


@pytest.fixture(scope="module")
def design_review(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    work = tmp_path_factory.mktemp("review")
    argv = ["fsw", "design", "--mission", "pathfinder-class", "--runs", "100",
            "--preliminary", "--out", str(work / "d.toml"), "--report", str(work / "review"),
            "--json"]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(argv) == 0
    return work / "review", json.loads(buf.getvalue())


def test_design_report_has_every_part_and_the_json_numbers(
        design_review: tuple[Path, dict[str, Any]]) -> None:
    review, report = design_review
    page = review / "report.html"
    assert report["report_files"][0] == str(page)
    assert all(Path(f).is_file() for f in report["report_files"])
    p = check_page(page, report,
                   {"mission", "parameters", "verification_success", "margins",
                    "verification_deploy_reasons", "percentiles", "starting_success",
                    "sensitivity", "provenance", "inputs"},
                   {"verification_margins", "verification_deploy_reasons", "starting_margins",
                    "starting_deploy_reasons", "sensitivity"})
    keys = {c["key"] for c in p.cells}
    # the designed parameters, the margins at the tails and the sensitivity shares
    assert {f"parameters/{k}" for k in ("deploy_ratio", "backup_delay_s")} <= keys
    assert {f"verification/margins/{m}/tail" for m in report["verification"]["margins"]} <= keys
    assert any(k.startswith("sensitivity/outputs/") for k in keys)
    text = page.read_text()
    for rule in (r["rule"] for r in report["rationale"].values()):
        assert rule.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")[:40] in (
            text.replace("&#x27;", "'").replace("&quot;", '"'))
    for i in report["inputs"]:  # every input's hash, and the tool's version
        assert i["sha256"] in text
    assert report["code_version"] in text and "PRELIMINARY DRAFT" in text


def test_refused_design_report_names_why(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    review = tmp_path / "review"
    code = main(["fsw", "design", "--mission", "pathfinder-class", "--runs", "100",
                 "--preliminary", "--set", "qualification.max_mach=0.5", "--no-alternatives",
                 "--out", str(tmp_path / "d.toml"), "--report", str(review), "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code == 1 and not (tmp_path / "d.toml").exists()
    text = (review / "report.html").read_text()
    assert "REFUSED" in text and report["binding_limit"] in text
    for c in parse(review / "report.html").cells:
        assert float(c["value"]) == float(lookup(report, c["key"]))


def test_campaign_summary_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out, review = tmp_path / "c", tmp_path / "review"
    assert main(["campaign", "kaplan-demo", "--runs", "60", "--out", str(out), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["campaign", "summary", str(out), "--sensitivity", "--require-success", "0.5",
                 "--report", str(review), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    check_page(review / "report.html", summary,
               {"campaign", "success", "deploy_reasons", "percentiles", "sensitivity", "gate",
                "provenance", "inputs"},
               {"deploy_reasons", "deploy_conditions", "sensitivity"})
    assert summary["report_files"][0] == str(review / "report.html")


def test_report_directory_refused_up_front(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code = main(["fsw", "design", "--mission", "pathfinder-class", "--runs", "100",
                 "--preliminary", "--out", str(tmp_path / "d.toml"), "--report", str(blocker)])
    err = capsys.readouterr().err
    assert code == 2 and "--report" in err and not (tmp_path / "d.toml").exists()
    assert main(["fsw", "design", "--max-deploy-velocity-mps", "400", "--report",
                 str(tmp_path / "r")]) == 2
    assert "--report" in capsys.readouterr().err


#: the page's own check, run by the browser after it has loaded: every image decoded
#: with a size, and the body laid out with some height
PROBE = """<script>
window.addEventListener("load", () => {
  const imgs = Array.from(document.images);
  const bad = imgs.filter(i => !(i.complete && i.naturalWidth > 0 && i.naturalHeight > 0));
  document.body.setAttribute("data-probe", JSON.stringify({images: imgs.length,
    broken: bad.length, height: document.body.scrollHeight}));
});
</script></body>"""


def browser() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.slow
def test_report_renders_in_a_real_browser(design_review: tuple[Path, dict[str, Any]],
                                          tmp_path: Path) -> None:
    """Headless Chromium (Debian's, installed by .ci/run) draws the page: every figure
    decoded (none broken), a screenshot that is not blank."""
    exe = browser()
    if exe is None:
        if os.environ.get("CHUTE_REQUIRE_BROWSER"):
            pytest.fail("CHUTE_REQUIRE_BROWSER is set and no chromium is installed")
        pytest.skip("no chromium on this machine (.ci/run installs Debian's)")
    review, _ = design_review
    probed = tmp_path / "probed.html"
    probed.write_text((review / "report.html").read_text().replace("</body>", PROBE))
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=10000"]
    dom = subprocess.run([exe, *flags, "--dump-dom", probed.as_uri()], capture_output=True,
                         text=True, timeout=180)
    start = dom.stdout.index('data-probe="') + len('data-probe="')
    probe = json.loads(dom.stdout[start:dom.stdout.index('"', start)].replace("&quot;", '"'))
    assert probe["images"] == 5 and probe["broken"] == 0 and probe["height"] > 2000, probe
    shot = tmp_path / "shot.png"
    subprocess.run([exe, *flags, f"--screenshot={shot}", "--window-size=1200,2400",
                    (review / "report.html").as_uri()], capture_output=True, timeout=180)
    import matplotlib.image as mpimg
    import numpy as np

    pixels = mpimg.imread(shot)[..., :3]
    assert pixels.shape[:2] == (2400, 1200)
    ink = np.mean(np.any(pixels < 0.9, axis=-1))  # not a blank page: text, tables, figures
    assert 0.02 < ink < 0.9, ink


@pytest.mark.parametrize("path", [["fsw", "design"], ["campaign"]])
def test_help_names_the_report(path: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main([*path, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--report DIR" in text and "report.html" in text and "SVG" in text

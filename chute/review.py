"""The design-review report: one self-contained HTML page and its figures.

``chute fsw design --mission NAME --report DIR`` and ``chute campaign summary DIR
--report DIR`` (or :meth:`chute.api.Design.write_report`,
:meth:`chute.api.Campaign.write_report`) write ``DIR/report.html`` with every figure
embedded (base64 PNG), and each figure beside it as PNG and SVG.

Every number the page shows is one of the command's ``--json`` values: its cell carries
the value's path in that JSON, its keys joined by "/" (``data-key="verification/margins/
mach/tail"``), and the value itself (``data-value``, Python's ``repr``), so a reader (and the test,
``tests/integration/test_review.py``) can check the page against the JSON it came from.
Nothing is computed for the page alone.
"""

from __future__ import annotations

import base64
import html
import io
import math
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

#: The page's name inside the report directory.
PAGE = "report.html"

_STYLE = """
body { font-family: sans-serif; max-width: 70em; margin: 2em auto; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.5em 0 1em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: left; vertical-align: top; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
.refused { color: #a00; font-weight: bold; } .ok { color: #060; font-weight: bold; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
.small { color: #666; font-size: 0.85em; }
"""


def tool_version() -> str:
    """The installed chute's version (``unknown`` when run from a tree not installed)."""
    try:
        return version("chute")
    except PackageNotFoundError:
        return "unknown"


def _shown(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return "-" if value is None else str(value).lower()
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return "-"
        return f"{value:.6g}"
    return str(value)


class Page:
    """An HTML page built section by section; every number cell names its JSON path."""

    def __init__(self, title: str) -> None:
        self.title = title
        self.parts: list[str] = []
        self.figures: list[tuple[str, str, bytes]] = []

    def heading(self, text: str) -> None:
        """A section heading."""
        self.parts.append(f"<h2>{html.escape(text)}</h2>")

    def text(self, text: str, cls: str = "") -> None:
        """A paragraph."""
        c = f' class="{cls}"' if cls else ""
        self.parts.append(f"<p{c}>{html.escape(text)}</p>")

    def cell(self, value: Any, key: str | None) -> str:
        """A table cell; a number's carries its JSON path and exact value."""
        if key is not None and isinstance(value, int | float) and not isinstance(value, bool):
            return (f'<td class="num" data-key="{html.escape(key)}" '
                    f'data-value="{html.escape(repr(value))}">{html.escape(_shown(value))}</td>')
        return f"<td>{html.escape(_shown(value))}</td>"

    def table(self, name: str, header: list[str],
              rows: list[list[tuple[Any, str | None]]]) -> None:
        """A table named ``name`` (``data-table``); each cell is (value, JSON path)."""
        head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
        body = "".join("<tr>" + "".join(self.cell(v, k) for v, k in row) + "</tr>"
                       for row in rows)
        self.parts.append(f'<table data-table="{html.escape(name)}"><thead><tr>{head}</tr>'
                          f"</thead><tbody>{body}</tbody></table>")

    def figure(self, name: str, caption: str, fig: Any) -> None:
        """Embed a matplotlib figure (PNG, base64) and keep its PNG and SVG for the files."""
        import matplotlib.pyplot as plt

        try:
            png, svg = io.BytesIO(), io.BytesIO()
            fig.savefig(png, format="png", dpi=110, bbox_inches="tight")
            fig.savefig(svg, format="svg", bbox_inches="tight")
        finally:
            plt.close(fig)
        self.figures.append((name, "png", png.getvalue()))
        self.figures.append((name, "svg", svg.getvalue()))
        data = base64.b64encode(png.getvalue()).decode("ascii")
        self.parts.append(f'<figure data-figure="{html.escape(name)}"><img alt="'
                          f'{html.escape(caption)}" src="data:image/png;base64,{data}">'
                          f"<figcaption>{html.escape(caption)}</figcaption></figure>")

    def html(self) -> str:
        """The whole page."""
        return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
                f"<title>{html.escape(self.title)}</title><style>{_STYLE}</style></head>"
                f"<body><h1>{html.escape(self.title)}</h1>" + "\n".join(self.parts)
                + "</body></html>\n")

    def write(self, out: Path) -> list[str]:
        """Write the page and its figures into ``out``, each file atomically; the paths
        written, the page first."""
        from sim.files import write_atomic

        out.mkdir(parents=True, exist_ok=True)
        written = []
        for name, kind, data in self.figures:
            target = out / f"{name}.{kind}"
            write_atomic(target, lambda p, d=data: p.write_bytes(d))
            written.append(str(target))
        page = out / PAGE
        text = self.html()
        write_atomic(page, lambda p: p.write_text(text, encoding="utf-8"))
        return [str(page), *written]


# ------------------------------------------------------------------ sections


def _provenance(page: Page, record: dict[str, Any]) -> None:
    page.heading("Provenance")
    rows = [[("tool version", None), (tool_version(), None)],
            [("code version", None), (record.get("code_version") or "-", None)],
            [("configuration hash", None), (record.get("config_hash") or "-", None)]]
    page.table("provenance", ["item", "value"], rows)
    inputs = record.get("inputs") or []
    if inputs:
        page.table("inputs", ["input file", "sha256"],
                   [[(i["path"], None), (i["sha256"], None)] for i in inputs])


def _warnings(page: Page, record: dict[str, Any]) -> None:
    warnings = record.get("warnings") or []
    bad = (record.get("invalid_draws") or {}).get("count", 0)
    page.heading("Warnings")
    if not warnings and not bad:
        page.text("none")
    for w in warnings:
        page.text(f"warning: {w}")
    if bad:
        page.text(f"{bad} invalid draw(s), inputs a model refused, are not counted: "
                  + ", ".join(f"{n} x {r}" for r, n in record["invalid_draws"]["reasons"]
                              .items()))


def _margins(page: Page, margins: dict[str, dict[str, float]], key: str) -> None:
    page.table("margins", ["limit", "3-sigma tail", "limit value",
                           "margin (fraction of the limit)"],
               [[(name, None), (m["tail"], f"{key}/{name}/tail"),
                 (m["limit"], f"{key}/{name}/limit"), (m["margin"], f"{key}/{name}/margin")]
                for name, m in margins.items()])


def _success(page: Page, v: dict[str, Any], key: str, name: str) -> None:
    def k(leaf: str) -> str:
        return f"{key}/{leaf}" if key else leaf

    lo, hi = v["success_interval_95"]
    page.table(name, ["runs", "runs counted", "P(success)", "95% Wilson low", "95% Wilson high"],
               [[(v["runs"], k("runs")), (v["runs_counted"], k("runs_counted")),
                 (v["success_probability"], k("success_probability")),
                 (lo, k("success_interval_95/0")), (hi, k("success_interval_95/1"))]])


def _reasons(page: Page, reasons: dict[str, int], key: str, name: str) -> None:
    page.table(name, ["deploy reason", "runs"],
               [[(r, None), (n, f"{key}/{r}")] for r, n in reasons.items()])


def _percentiles(page: Page, percentiles: dict[str, dict[str, float | None]], key: str) -> None:
    names = list(next(iter(percentiles.values())).keys()) if percentiles else []
    page.table("percentiles", ["quantity", *names],
               [[(q, None), *((row[p], f"{key}/{q}/{p}") for p in names)]
                for q, row in percentiles.items()])


def _sensitivity(page: Page, s: dict[str, Any], key: str) -> None:
    from sim.campaign.sensitivity import sensitivity_figure

    page.heading("Sensitivity")
    page.text(f"estimator: {s['estimator']}", "small")
    rows = []
    for out, r in s["outputs"].items():
        for i, e in enumerate(r.get("ranking", [])):
            k = f"{key}/outputs/{out}/ranking/{i}"
            rows.append([(out, None), (e["input"], None), (e["share"], f"{k}/share"),
                         (e["interval_95"][0], f"{k}/interval_95/0"),
                         (e["interval_95"][1], f"{k}/interval_95/1")])
    page.table("sensitivity", ["output", "input", "share of variance", "95% low", "95% high"],
               rows)
    page.figure("sensitivity", "each input's share of each deploy quantity's variance, with "
                "its 95% bootstrap interval", sensitivity_figure(s))


def _margin_figure(margins: dict[str, dict[str, float]], title: str) -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(margins)
    values = [margins[n]["margin"] * 100.0 for n in names]
    fig, ax = plt.subplots(figsize=(6.4, 0.5 + 0.45 * max(len(names), 1)))
    ax.barh(names, values, color=["#2a7" if v >= 0 else "#c33" for v in values])
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("margin at the 3-sigma tail, % of the limit")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig


def _reasons_figure(reasons: dict[str, int], title: str) -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 2.6))
    names = list(reasons) or ["none"]
    ax.bar(names, [reasons.get(n, 0) for n in names], color="#47a")
    ax.set_ylabel("runs")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig


# ------------------------------------------------------------------ design


def design_page(report: dict[str, Any]) -> Page:
    """The page of a corridor design's report (``chute fsw design --mission --json``)."""
    mission = report.get("mission", "?")
    page = Page(f"Design review: trigger parameters for mission {mission}")
    refused = "problems" in report
    if refused:
        page.text(f"REFUSED: no parameter set qualifies; the binding limit is "
                  f"{report['binding_limit']}", "refused")
        for p in report["problems"]:
            page.text(p)
    else:
        page.text("QUALIFIED" if report.get("qualified") else
                  "PRELIMINARY DRAFT, not qualified (fewer runs than the 3-sigma tails need)",
                  "ok" if report.get("qualified") else "refused")
    page.table("mission", ["mission", "runs", "seed", "settings"],
               [[(mission, None), (report.get("runs"), "runs"), (report.get("seed"), "seed"),
                 (" ".join(report.get("overrides") or []) or "-", None)]])
    params = report.get("parameters") or {}
    if params:
        page.heading("Parameters and their rationale")
        starting = report.get("starting_parameters") or {}
        rationale = report.get("rationale") or {}
        page.table("parameters", ["parameter", "designed", "was", "rule"],
                   [[(k, None), (v, f"parameters/{k}"),
                     (starting.get(k, "-"), f"starting_parameters/{k}" if k in starting
                      else None), (rationale.get(k, {}).get("rule", "-"), None)]
                    for k, v in params.items()])
    for label, key in (("designed set", "verification"), ("starting set", "starting")):
        v = report.get(key)
        if not v:
            continue
        page.heading(f"Verification of the {label}")
        _success(page, v, key, f"{key}_success")
        if v.get("margins"):
            _margins(page, v["margins"], f"{key}/margins")
            page.figure(f"{key}_margins", f"the {label}'s margins at the 3-sigma tails",
                        _margin_figure(v["margins"], f"{mission}: {label}, margins at the "
                                       "3-sigma tails"))
        _reasons(page, v.get("deploy_reasons") or {}, f"{key}/deploy_reasons",
                 f"{key}_deploy_reasons")
        page.figure(f"{key}_deploy_reasons", f"the {label}'s deploy reasons",
                    _reasons_figure(v.get("deploy_reasons") or {},
                                    f"{mission}: {label}, deploy reasons"))
        if v.get("percentiles"):
            _percentiles(page, v["percentiles"], f"{key}/percentiles")
    if "nominal_window" in report:
        page.heading("The nominal entry in the box")
        page.text(report["nominal_window"]["text"])
    if report.get("alternatives"):
        page.heading("What would qualify (each knob alone)")
        page.table("alternatives", ["setting", "value", "qualified", "note"],
                   [[(a["set"], None), (a["value"], f"alternatives/{i}/value"),
                     (a["qualified"], None), (a.get("shown") or a.get("why") or "", None)]
                    for i, a in enumerate(report["alternatives"])])
    if report.get("comparison"):
        page.heading("Backup comparison")
        page.table("comparison", ["backup", "qualified", "widest FPA 3-sigma, deg"],
                   [[(r["backup"], None), (r["qualified"], None),
                     (r["widest_flight_path_angle_3sigma_deg"],
                      f"comparison/{i}/widest_flight_path_angle_3sigma_deg")]
                    for i, r in enumerate(report["comparison"])])
    if report.get("sensitivity"):
        _sensitivity(page, report["sensitivity"], "sensitivity")
    _warnings(page, report)
    _provenance(page, report)
    return page


def write_design_report(report: dict[str, Any], out: Path) -> list[str]:
    """Write a design's review page and figures into ``out``; the files written (also put
    in ``report["report_files"]``)."""
    return _recorded(report, design_page(report).write(Path(out)))


# ------------------------------------------------------------------ campaign


def _histograms(table: Any, summary: dict[str, Any]) -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    quantities = [q for q in ("deploy_velocity_mps", "deploy_altitude_m", "deploy_mach",
                              "deploy_dynamic_pressure_pa") if q in table.column_names]
    fig, axes = plt.subplots(1, max(len(quantities), 1), figsize=(3.0 * max(len(quantities), 1),
                                                                  2.6))
    axes = np.atleast_1d(axes)
    for ax, q in zip(axes, quantities, strict=False):
        x = np.asarray(table.column(q).to_numpy(zero_copy_only=False), dtype=float)
        x = x[np.isfinite(x)]
        if x.size:
            ax.hist(x, bins=40, color="#47a")
        ax.set_title(q, fontsize=8)
        ax.tick_params(labelsize=7)
    fig.suptitle(f"{summary.get('campaign')}: deploy conditions over "
                 f"{summary.get('runs')} runs", fontsize=9)
    fig.tight_layout()
    return fig


def campaign_page(summary: dict[str, Any], results: Path) -> Page:
    """The page of a campaign's summary (``chute campaign summary DIR --json``) over the
    results directory's table (its histograms)."""
    import pyarrow.parquet as pq

    name = summary.get("campaign", "?")
    page = Page(f"Campaign review: {name}")
    gate = summary.get("gate")
    if gate:
        page.text(f"qualification gate {'passed' if gate['passed'] else 'FAILED'}: "
                  f"required 95% Wilson low {gate['require_success']:g}",
                  "ok" if gate["passed"] else "refused")
        page.table("gate", ["required", "95% Wilson low", "passed"],
                   [[(gate["require_success"], "gate/require_success"),
                     (gate["wilson_low"], "gate/wilson_low"), (gate["passed"], None)]])
    page.table("campaign", ["campaign", "runs", "root seed", "model", "settings"],
               [[(name, None), (summary.get("runs"), "runs"),
                 (summary.get("root_seed"), "root_seed"), (summary.get("model"), None),
                 (" ".join(summary.get("overrides") or []) or "-", None)]])
    page.heading("Success")
    _success(page, summary, "", "success")
    page.heading("Deploy reasons")
    _reasons(page, summary.get("deploy_reasons") or {}, "deploy_reasons", "deploy_reasons")
    page.figure("deploy_reasons", "deploy reasons", _reasons_figure(
        summary.get("deploy_reasons") or {}, f"{name}: deploy reasons"))
    if summary.get("failures"):
        page.table("failures", ["first failing check", "runs"],
                   [[(k, None), (n, f"failures/{k}")] for k, n in summary["failures"].items()])
    page.heading("Deploy conditions")
    _percentiles(page, summary.get("percentiles") or {}, "percentiles")
    page.figure("deploy_conditions", "histograms of the deploy conditions",
                _histograms(pq.read_table(results), summary))
    if summary.get("sensitivity"):
        _sensitivity(page, summary["sensitivity"], "sensitivity")
    _warnings(page, summary)
    _provenance(page, summary)
    return page


def write_campaign_report(summary: dict[str, Any], results_dir: Path, out: Path) -> list[str]:
    """Write a campaign's review page and figures into ``out``; the files written (also
    put in ``summary["report_files"]``)."""
    page = campaign_page(summary, Path(results_dir) / "results.parquet")
    return _recorded(summary, page.write(Path(out)))


def _recorded(record: dict[str, Any], files: list[str]) -> list[str]:
    record["report_files"] = files
    return files

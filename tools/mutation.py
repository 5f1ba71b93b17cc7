"""Mutation testing of the flight software and its ground-side parsers (``make mutation``).

Runs mutmut 3 over three scopes with the fast tests named in ``[tool.mutmut]`` of
pyproject.toml, then writes ``out/mutation/summary.json``::

    {"killed": N, "survived": N, "equivalent": N, "timeout": N, "score": killed / (killed +
     survived), "scopes": {scope: {... the same counts, "target", "met"}},
     "survivors": [{"scope", "file", "line", "function", "change"}, ...],
     "equivalents": [{..., "reason"}], ...}

A survivor that matches an entry of ``tools/mutation_equivalents.toml`` (same function,
same change) is counted as equivalent, not survived; docs/testing.md lists every entry
with its reason (``python tools/mutation.py --docs`` prints that table). A mutant no test
reaches counts as survived: nothing would catch it. Exit status 1 when a scope misses
its target, 2 for bad usage.

Usage::

    python tools/mutation.py            # a fresh run of every scope, then the summary
    python tools/mutation.py --summary  # the summary of the last run only
    python tools/mutation.py --docs     # the equivalents table of docs/testing.md
"""

from __future__ import annotations

import argparse
import ast
import fnmatch
import importlib.metadata
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "out" / "mutation"
MUTANTS = OUT / "mutants"
EQUIVALENTS = ROOT / "tools" / "mutation_equivalents.toml"

_FC = "hil.flight_computer.xǁFlightComputerǁ"
#: Each scope's mutants by mutmut name pattern, and the score it must reach.
SCOPES: dict[str, tuple[tuple[str, ...], float]] = {
    "flightsw": (("flightsw.*",), 0.95),
    "hil": ((
        "hil.flight_computer.x_param_type__*", "hil.flight_computer.x_wire_value__*",
        f"{_FC}handle__*", f"{_FC}_for_us__*", f"{_FC}_on_command__*", f"{_FC}_ack__*",
        f"{_FC}_apply_commands__*", f"{_FC}_param_value__*", f"{_FC}_on_param_read__*",
        f"{_FC}_on_param_set__*", "hil.flight_computer.x_named_report__*",
        "hil.flight_computer.x_summary_codes__*"), 0.90),
    "campaign": ((
        "sim.campaign.spec.x__split_key__*", "sim.campaign.spec.x__length_key__*",
        "sim.campaign.spec.x__parse_perturbation__*", "sim.campaign.spec.x__parse_dispersion__*",
        "sim.campaign.spec.x_truncated_normal_ppf__*", "sim.campaign.spec.x__draw__*",
        "sim.campaign.spec.x_support_values__*"), 0.90),
}

# mutmut's exit-code classes (mutmut.stats.status_by_exit_code)
_KILLED = {1, 3, -11, -9}
_SURVIVED = {0}
_NO_TESTS = {5, 33}
_TIMEOUT = {36, -24, 24, 152, 255}


@dataclass(frozen=True)
class Mutant:
    """One mutant of a scope: its mutmut name, file, line and change."""

    name: str
    scope: str
    status: str
    file: str
    line: int
    function: str
    change: str


def scope_of(name: str) -> str | None:
    """The scope a mutmut mutant name belongs to, or None."""
    for scope, (patterns, _) in SCOPES.items():
        if any(fnmatch.fnmatchcase(name, p) for p in patterns):
            return scope
    return None


def _status(code: int | None) -> str:
    if code in _KILLED:
        return "killed"
    if code in _SURVIVED:
        return "survived"
    if code in _NO_TESTS:
        return "no tests"
    if code in _TIMEOUT:
        return "timeout"
    return "not checked" if code is None else f"suspicious (exit {code})"


def _function_lines(path: Path) -> dict[str, int]:
    """First line of every function and method, by mutmut's mangled name."""
    tree = ast.parse(path.read_text())
    lines: dict[str, int] = {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            lines[f"x_{node.name}"] = node.lineno
        elif isinstance(node, ast.ClassDef):
            for item in node.body:
                if isinstance(item, ast.FunctionDef):
                    lines[f"xǁ{node.name}ǁ{item.name}"] = item.lineno
    return lines


def _readable(mangled: str) -> str:
    return mangled.removeprefix("x_").replace("xǁ", "").replace("ǁ", ".")


def collect() -> list[Mutant]:
    """Every mutant of every scope in the last run, with its change and file line."""
    from mutmut.mutation.diff_apply import get_diff_for_mutant

    found: list[Mutant] = []
    for meta in sorted(MUTANTS.rglob("*.py.meta")):
        rel = meta.relative_to(MUTANTS).with_suffix("")  # the source file, relative
        try:
            codes = json.loads(meta.read_text())["exit_code_by_key"]
        except json.JSONDecodeError:  # being rewritten by a run still going: read it again
            time.sleep(0.5)
            codes = json.loads(meta.read_text())["exit_code_by_key"]
        lines = _function_lines(ROOT / rel)
        for name, code in codes.items():
            scope = scope_of(name)
            if scope is None:
                continue
            status = _status(code)
            mangled = name.rpartition(".")[2].rsplit("__mutmut_", 1)[0]
            change, line = "", lines.get(mangled, 0)
            if status in ("survived", "no tests"):
                diff = get_diff_for_mutant(name, path=MUTANTS / rel).splitlines()
                hunk = next((d for d in diff if d.startswith("@@")), "@@ -1 @@")
                start = int(re.match(r"@@ -(\d+)", hunk).group(1))  # type: ignore[union-attr]
                body = diff[diff.index(hunk) + 1:] if hunk in diff else []
                first = next((i for i, d in enumerate(body) if d[:1] in "+-"), 0)
                line = lines.get(mangled, 1) + start - 1 + first
                change = "\n".join(d for d in body if d[:1] in "+-")
            found.append(Mutant(name, scope, status, str(rel), line, _readable(mangled),
                                change))
    return found


def load_equivalents() -> list[dict[str, str]]:
    """The mutants classed as equivalent, each with the reason (tools/mutation_equivalents.toml)."""
    entries = tomllib.loads(EQUIVALENTS.read_text()).get("equivalent", [])
    problems = [f"entry {i}: needs {k}" for i, e in enumerate(entries)
                for k in ("function", "change", "reason") if not e.get(k)]
    if problems:
        raise SystemExit("tools/mutation_equivalents.toml: " + "; ".join(problems))
    return entries


def _normal(change: str) -> list[str]:
    """Diff lines with their sign kept and indentation and spacing ignored."""
    return [line[0] + " ".join(line[1:].split()) for line in change.strip().splitlines()
            if line.strip()]


def summarise(mutants: list[Mutant], elapsed_s: float | None) -> dict[str, Any]:
    """Counts per scope and in all, every survivor, every equivalent with its reason."""
    equivalents = load_equivalents()
    used: set[int] = set()
    scopes: dict[str, dict[str, Any]] = {}
    survivors: list[dict[str, Any]] = []
    matched: list[dict[str, Any]] = []
    for scope, (_, target) in SCOPES.items():
        counts = {"killed": 0, "survived": 0, "equivalent": 0, "timeout": 0, "no_tests": 0,
                  "not_checked": 0}
        for m in (m for m in mutants if m.scope == scope):
            if m.status == "killed":
                counts["killed"] += 1
                continue
            if m.status == "timeout":
                counts["timeout"] += 1
                continue
            if m.status == "not checked":
                counts["not_checked"] += 1
                continue
            row = {"scope": scope, "file": m.file, "line": m.line, "function": m.function,
                   "mutant": m.name, "change": m.change, "status": m.status}
            eq = next((i for i, e in enumerate(equivalents) if e["function"] == m.function
                       and _normal(e["change"]) == _normal(m.change)), None)
            if eq is not None and m.status == "survived":
                used.add(eq)
                counts["equivalent"] += 1
                matched.append({**row, "reason": equivalents[eq]["reason"]})
                continue
            counts["survived"] += 1
            counts["no_tests"] += m.status == "no tests"
            survivors.append(row)
        tested = counts["killed"] + counts["survived"]
        score = counts["killed"] / tested if tested else 0.0
        scopes[scope] = {**counts, "score": round(score, 4), "target": target,
                         "met": score >= target and counts["not_checked"] == 0}
    total = {k: sum(s[k] for s in scopes.values())
             for k in ("killed", "survived", "equivalent", "timeout")}
    tested = total["killed"] + total["survived"]
    try:
        version = importlib.metadata.version("mutmut")
    except importlib.metadata.PackageNotFoundError:
        version = "not installed"
    return {
        **total,
        "score": round(total["killed"] / tested, 4) if tested else 0.0,
        "scopes": scopes,
        "survivors": survivors,
        "equivalents": matched,
        "unused_equivalents": [e for i, e in enumerate(equivalents) if i not in used],
        "tool": f"mutmut {version}",
        "elapsed_s": None if elapsed_s is None else round(elapsed_s, 1),
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                    "platform": platform.platform()},
    }


def run_mutmut() -> float:
    """A fresh mutmut run of every scope; the seconds it took."""
    shutil.rmtree(MUTANTS, ignore_errors=True)
    patterns = [p for ps, _ in SCOPES.values() for p in ps]
    env = {**os.environ, "CHUTE_MUTATION": "1"}
    mutmut = Path(sys.executable).with_name("mutmut")
    start = time.perf_counter()
    res = subprocess.run([str(mutmut), "run", *patterns], cwd=ROOT, env=env, check=False)
    if res.returncode != 0:
        raise SystemExit(f"mutmut run failed (exit {res.returncode})")
    return time.perf_counter() - start


def docs_table() -> str:
    """The equivalents table for docs/testing.md (Markdown)."""
    rows = ["| function | change | why it is equivalent |", "|---|---|---|"]
    for e in load_equivalents():
        change = "<br>".join(f"`{line}`" for line in e["change"].strip().splitlines())
        rows.append(f"| `{e['function']}` | {change} | {' '.join(e['reason'].split())} |")
    return "\n".join(rows) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--summary", action="store_true", help="summarise the last run only")
    parser.add_argument("--docs", action="store_true",
                        help="print docs/testing.md's equivalents table")
    args = parser.parse_args(argv)
    if args.docs:
        sys.stdout.write(docs_table())
        return 0
    elapsed = None
    if not args.summary:
        elapsed = run_mutmut()
    elif not MUTANTS.is_dir():
        print(f"no mutation run in {MUTANTS}: run `make mutation` first", file=sys.stderr)
        return 2
    os.chdir(ROOT)  # mutmut's diff reader resolves its paths from the project root
    summary = summarise(collect(), elapsed)
    tmp = OUT / "summary.json.tmp"
    tmp.write_text(json.dumps(summary, indent=1) + "\n")
    tmp.replace(OUT / "summary.json")
    for scope, s in summary["scopes"].items():
        print(f"{scope:9s} score {s['score']:.3f} (target {s['target']:.2f}): "
              f"{s['killed']} killed, {s['survived']} survived ({s['no_tests']} reached by no "
              f"test), {s['equivalent']} equivalent, {s['timeout']} timeout"
              + ("" if s["met"] else "  BELOW TARGET"))
    print(f"all       score {summary['score']:.3f}; {len(summary['survivors'])} survivors "
          f"listed in {OUT / 'summary.json'}"
          + (f"; {summary['elapsed_s']:.0f} s on {os.cpu_count()} cores" if elapsed else ""))
    for e in summary["unused_equivalents"]:
        print(f"note: equivalent entry matched no survivor: {e['function']}: "
              f"{e['change'].strip().splitlines()[0]}", file=sys.stderr)
    return 0 if all(s["met"] for s in summary["scopes"].values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())

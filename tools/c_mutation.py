"""Mutation testing of the trigger in C (``flightsw/c/trigger.c``): part of ``make mutation``.

Each mutant is one operator of the unit's code changed (a comparison, a logical or
arithmetic operator, a boolean literal, a negation dropped), compiled as the test driver
(``sim.ccore.build("driver", replace=...)``) and fed the differential stream
(``tests/differential/diffkit.py``, :data:`FRAMES` frames); it is killed when its rows
(outputs and telemetry) or its whole state after any record differ from the
reference's (``flightsw.trigger``), bit for bit, or when the driver fails; a mutant
whose rows and states match is flown again under AddressSanitizer and
UndefinedBehaviorSanitizer, which kill one that reads or writes out of bounds (a loop
bound moved by one). A mutant the compiler refuses (``-Werror``: a warning about it is
an error) is "stillborn" (counted apart). A survivor
that matches an entry of ``tools/c_mutation_equivalents.toml`` (the same source line and
change) is equivalent: the entry says why no input can tell it apart (a defensive
bound, a guard that valid parameters never reach). Any other survivor fails the run.

Writes ``out/mutation/c_summary.json``; prints one line per survivor. Exit 1 when a
mutant survives that is not an equivalent, 2 for bad usage.

Usage::

    python tools/c_mutation.py              # every mutant
    python tools/c_mutation.py --limit 20   # the first 20 sites' mutants (spread evenly)
    python tools/c_mutation.py --list       # the mutants, not run
    python tools/c_mutation.py --docs       # the equivalents table of docs/testing.md
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests"), str(ROOT / "tests" / "differential")]

OUT = ROOT / "out" / "mutation"
EQUIVALENTS = ROOT / "tools" / "c_mutation_equivalents.toml"
SOURCE = "trigger.c"
#: Frames of the stream each mutant flies (a fifth of the differential test's million:
#: every mutant this kills, the million kills too; docs/testing.md).
FRAMES = 200_000
SEED = 32
#: Boundary probes at the stream's head (``diffkit.probe_cases``: each guard of a window,
#: of the sensed-velocity backup and of the spike line met at exact equality).
PROBES = 60

#: operator -> its replacement (one mutant per site and entry).
OPERATORS: tuple[tuple[str, str], ...] = (
    ("<=", "<"), (">=", ">"), ("<", "<="), (">", ">="), ("==", "!="), ("!=", "=="),
    ("&&", "||"), ("||", "&&"), (" + ", " - "), (" - ", " + "), (" * ", " / "),
    ("true", "false"), ("false", "true"), ("!", ""),
)
_TOKEN = re.compile(r"<=|>=|==|!=|&&|\|\||(?<![<>=!-])[<>](?![<>=])| [+*-] |\btrue\b|\bfalse\b"
                    r"|!(?!=)")


@dataclass(frozen=True)
class Mutant:
    """One change: the line (1-based), the column, the operator and its replacement."""

    line: int
    column: int
    old: str
    new: str
    text: str

    @property
    def change(self) -> str:
        """``old -> new`` as the equivalents file writes it."""
        return f"{self.old.strip() or self.old} -> {self.new.strip() or '(nothing)'}"

    def apply(self, source: str) -> str:
        """The source with this change made."""
        lines = source.split("\n")
        row = lines[self.line - 1]
        lines[self.line - 1] = row[:self.column] + self.new + row[self.column + len(self.old):]
        return "\n".join(lines)


#: Functions left unmutated, and why: what they compute no flight reads.
EXCLUDED = {"trigger_sizeof": "the structures' sizes for a binding (sim.ccore checks them "
            "at load; the driver never asks)"}


def _code_lines(source: str) -> list[tuple[int, str]]:
    """(line number, code) of the function bodies: no comments, preprocessor lines,
    the two data tables, includes or declarations outside a function, nor the
    functions of :data:`EXCLUDED`."""
    out = []
    depth = 0
    skipping = False
    in_comment = False
    in_table = False
    for n, row in enumerate(source.split("\n"), start=1):
        code = row
        if in_comment:
            if "*/" not in code:
                continue
            code = " " * (code.index("*/") + 2) + code[code.index("*/") + 2:]
            in_comment = False
        while "/*" in code:
            a = code.index("/*")
            b = code.find("*/", a + 2)
            if b < 0:
                code = code[:a]
                in_comment = True
                break
            code = code[:a] + " " * (b + 2 - a) + code[b + 2:]
        if code.lstrip().startswith("#"):
            continue
        if depth == 0 and re.search(r"\b(TRANSITIONS|FAULT_BITS)\[", code):
            in_table = True
        if depth == 0 and (head := re.match(r"^\w[\w\s*]*?\b(\w+)\(", code)):
            skipping = head.group(1) in EXCLUDED  # a function's signature
        if not in_table and not skipping and depth > 0:
            out.append((n, code))
        depth += code.count("{") - code.count("}")
        if in_table and depth == 0 and "};" in code:
            in_table = False
    return out


def mutants(source: str) -> list[Mutant]:
    """Every mutant of the unit's code, in source order."""
    found = []
    for n, code in _code_lines(source):
        for m in _TOKEN.finditer(code):
            token = m.group(0)
            for old, new in OPERATORS:
                if token == old:
                    found.append(Mutant(n, m.start(), old, new, source.split("\n")[n - 1].strip()))
    return found


def spread(items: list[Mutant], limit: int | None) -> list[Mutant]:
    """At most ``limit`` of ``items``, evenly through the file."""
    if limit is None or limit >= len(items):
        return items
    step = len(items) / limit
    return [items[int(i * step)] for i in range(limit)]


def load_equivalents() -> list[dict[str, str]]:
    """The equivalents file's entries (``code``, ``change``, ``reason``)."""
    return tomllib.loads(EQUIVALENTS.read_text()).get("equivalent", [])


def docs_table() -> str:
    """The equivalents as docs/testing.md's table (between its ``c-equivalents`` marks)."""
    rows = ["| line | change | why it is equivalent |", "|---|---|---|"]
    for e in load_equivalents():
        code = e["code"].replace("|", "\\|")
        rows.append(f"| `{code}` | `{e['change'].replace('|', chr(92) + '|')}` | "
                    f"{e['reason']} |")
    return "\n".join(rows) + "\n"


def _is_equivalent(m: Mutant, entries: list[dict[str, str]]) -> dict[str, str] | None:
    return next((e for e in entries if e["code"] == m.text and e["change"] == m.change), None)


def run(selected: list[Mutant], source: str) -> dict[str, object]:
    """Fly each mutant; the summary (counts, survivors, equivalents, stillborn)."""
    import diffkit

    from sim.ccore import BuildError, build

    stream = diffkit.random_stream(FRAMES, seed=SEED, probes=PROBES)
    want = diffkit.reference_rows(stream)
    want_states = diffkit.reference_states(stream).view(np.int64)
    data = diffkit.encode(stream)

    def differs(exe: Path, timeout: float) -> bool:
        got, states, done = diffkit.driver_rows_and_states(exe, data, timeout=timeout)
        return (done.returncode != 0 or states.shape != want_states.shape
                or bool(diffkit.first_difference(stream, want, got))
                or bool((states.view(np.int64) != want_states).any()))

    if differs(build("driver"), 300):
        raise SystemExit("c_mutation: the unmutated unit does not match the reference")
    entries = load_equivalents()
    killed = 0
    survivors: list[dict[str, object]] = []
    equivalents: list[dict[str, object]] = []
    stillborn: list[dict[str, object]] = []
    t0 = time.perf_counter()
    for m in selected:
        row = {"line": m.line, "code": m.text, "change": m.change}
        try:
            exe = build("driver", directory=OUT / "c-mutants", replace={SOURCE: m.apply(source)})
        except BuildError:
            stillborn.append(row)
            continue
        dead = differs(exe, 120)
        exe.unlink(missing_ok=True)
        if not dead:
            # the same rows and states: out-of-bounds access the release build got away
            # with?
            exe = build("sanitize", directory=OUT / "c-mutants",
                        replace={SOURCE: m.apply(source)})
            dead = differs(exe, 300)
            exe.unlink(missing_ok=True)
        if dead:
            killed += 1
        elif (entry := _is_equivalent(m, entries)) is not None:
            equivalents.append({**row, "reason": entry["reason"]})
        else:
            survivors.append(row)
    scored = killed + len(survivors)
    return {"mutants": len(selected), "killed": killed, "survived": len(survivors),
            "equivalent": len(equivalents), "stillborn": len(stillborn),
            "score": killed / scored if scored else 1.0, "frames": FRAMES,
            "seconds": round(time.perf_counter() - t0, 1), "survivors": survivors,
            "equivalents": equivalents, "stillborn_mutants": stillborn}


def main(argv: list[str] | None = None) -> int:
    """The command line (module docstring)."""
    from sim.ccore import source_dir

    ap = argparse.ArgumentParser(prog="c_mutation", description=__doc__.split("\n")[0])
    ap.add_argument("--limit", type=int, help="at most this many mutants, spread evenly")
    ap.add_argument("--list", action="store_true", help="list the mutants, run none")
    ap.add_argument("--docs", action="store_true", help="print the equivalents table")
    args = ap.parse_args(argv)
    if args.docs:
        print(docs_table(), end="")
        return 0
    if args.limit is not None and args.limit < 1:
        ap.error(f"--limit {args.limit}: give 1 or more")
    source = (source_dir() / SOURCE).read_text()
    selected = spread(mutants(source), args.limit)
    if args.list:
        for m in selected:
            print(f"{SOURCE}:{m.line}: {m.change:>12}   {m.text}")
        print(f"{len(selected)} mutants")
        return 0
    summary = run(selected, source)
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "c_summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    for s in summary["survivors"]:  # type: ignore[attr-defined]
        print(f"SURVIVED {SOURCE}:{s['line']}: {s['change']}   {s['code']}")
    print(f"C mutants: {summary['killed']} killed, {summary['survived']} survived, "
          f"{summary['equivalent']} equivalent, {summary['stillborn']} stillborn of "
          f"{summary['mutants']} (score {summary['score']:.3f}, {summary['seconds']} s)")
    return 1 if summary["survived"] else 0


if __name__ == "__main__":
    raise SystemExit(main())

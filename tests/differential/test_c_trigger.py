"""The trigger in C (flightsw/c) against the reference (flightsw.trigger), bit for bit.

The slow tests feed one stream of 10^6 random frames (tests/differential/diffkit.py)
to the reference and to the released, the sanitized and the gcov builds of the C
unit's driver; the fast ones check the contract (codes, tables, structures) and a
shorter stream in process, the whole state compared after every record.
"""

from __future__ import annotations

import math
import re

import diffkit
import numpy as np
import pytest
from conftest import MILLION

from flightsw import (
    EVENTS,
    TRANSITIONS,
    BackupKind,
    ChannelHealth,
    Command,
    CommandId,
    CommandResult,
    DeployReason,
    EventId,
    Fault,
    FilterKind,
    Mode,
    Params,
    build_params,
    event_ids,
    format_event,
    handle_command,
    initial_state,
    step,
    telemetry,
)
from flightsw.trigger import fault_bits
from sim import ccore

HEADER = ccore.source_dir() / "trigger.h"
PREFIXES = {"MODE": Mode, "REASON": DeployReason, "EV": EventId, "FAULT": Fault,
            "HEALTH": ChannelHealth, "CMD": CommandId, "RESULT": CommandResult,
            "FILTER": FilterKind, "BACKUP": BackupKind}


def header_codes() -> dict[str, dict[str, int]]:
    """The header's enum constants by prefix: ``{"MODE": {"SAFE": 0, ...}, ...}``."""
    out: dict[str, dict[str, int]] = {k: {} for k in PREFIXES}
    for name, value in re.findall(r"TRIGGER_([A-Z_]+) = (-?\d+)", HEADER.read_text()):
        for prefix in PREFIXES:
            if name.startswith(prefix + "_"):
                out[prefix][name[len(prefix) + 1:]] = int(value)
    return out


def test_the_header_holds_the_references_codes_and_nothing_else() -> None:
    codes = header_codes()
    for prefix, enum in PREFIXES.items():
        got = dict(codes[prefix])
        if prefix == "EV":
            assert got.pop("COUNT") == max(EventId) + 1
        # REASON's member names are the reference's; the header spells them the same
        assert got == {m.name: int(m) for m in enum}, prefix


def test_the_transition_table_and_the_fault_bits_are_the_references() -> None:
    source = (ccore.source_dir() / "trigger.c").read_text()
    table = source[source.index("TRANSITIONS[N_TRANSITIONS] = {"):]
    table = table[:table.index("};")]
    rows = re.findall(r"\{TRIGGER_MODE_(\w+),\s*TRIGGER_MODE_(\w+),\s*TRIGGER_EV_(\w+)\}", table)
    assert rows == [(t.source.name, t.target.name, t.event.name) for t in TRANSITIONS]
    lib = ccore.library()
    bits = fault_bits(EVENTS)
    assert [lib.trigger_fault_bit(e) for e in range(len(bits))] == list(bits)
    assert lib.trigger_fault_bit(-1) == 0 and lib.trigger_fault_bit(200) == 0


def test_the_structures_bound_here_are_the_headers() -> None:
    import ctypes

    lib = ccore.library()  # raises when a size differs
    assert [name for name, _ in ccore.CParams._fields_] == list(Params._fields)
    assert [name for name, _ in ccore.CTelemetry._fields_] == list(
        ccore.Telemetry._fields)
    assert lib.trigger_sizeof(0) == ctypes.sizeof(ccore.CState)
    assert lib.trigger_sizeof(99) == -1


def test_the_parameter_table_header_is_generated_from_the_references_table() -> None:
    assert (ccore.source_dir() / "trigger_table.h").read_text() == ccore.table_header(), (
        "run: python -m sim.ccore table")


def test_parameters_compile_in_c_as_the_reference_compiles_them() -> None:
    """Random tables, a third of them refused: the C compile refuses the same ones and
    gives every compiled value bit for bit."""
    rng = np.random.default_rng(32)
    refused = 0
    for _ in range(3000):
        values = diffkit.random_table(rng)
        got = ccore.c_build_params(values)
        if diffkit.table_status(values) != 0.0:
            refused += 1
            assert got is None, values
            continue
        assert got is not None, values
        want = build_params(values)
        for name, _ in ccore.CParams._fields_:
            a, b = float(getattr(want, name)), float(getattr(got, name))
            assert a == b and math.copysign(1, a) == math.copysign(1, b), (name, values)
    assert 500 < refused < 2500


def test_a_refused_table_names_its_rows() -> None:
    """The bad-row mask marks the value out of range, and both sides of a cross-check."""
    import ctypes

    from flightsw import PARAMETERS

    index = {p.name: i for i, p in enumerate(PARAMETERS)}
    for values, rows in (({"deploy_ratio": 1.5}, {"deploy_ratio"}),
                         ({"filter_length": 2.5}, {"filter_length"}),
                         ({"deploy_vote_m": 6, "deploy_vote_n": 5},
                          {"deploy_vote_m", "deploy_vote_n"}),
                         ({"onset_threshold_mps2": 200.0},
                          {"onset_threshold_mps2", "min_peak_mps2"})):
        raw = (ctypes.c_double * len(PARAMETERS))(*ccore.raw_values(values))
        bad = ctypes.c_uint64()
        out = ccore.CParams()
        assert ccore.library().trigger_params_compile(raw, ctypes.byref(out),
                                                      ctypes.byref(bad)) == -2
        assert {n for n, i in index.items() if bad.value >> i & 1} == rows


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        fa, fb = float(a), float(b)  # type: ignore[arg-type]
        return (fa == fb and math.copysign(1, fa) == math.copysign(1, fb)) or (
            fa != fa and fb != fb)
    return a == b


def test_in_process_the_whole_state_is_the_references_after_every_record() -> None:
    """The ctypes core (what chute fsw --core c and the SIL flight computer fly) on
    ~30,000 frames: outputs, responses, telemetry and every field of the state."""
    core = ccore.core_named("c")
    stream = diffkit.random_stream(30_000, seed=7)
    checked = 0
    for case in diffkit.cases(stream):
        params = case[0][1]
        ps, cs = initial_state(params), core.initial_state(params)
        names = ccore.state_names(ps)
        for rec in case[1:]:
            if rec[0] == "command":
                ps, po = handle_command(ps, Command(rec[1], rec[2]), params)
                cs, co = core.handle_command(cs, Command(rec[1], rec[2]), params)
            else:
                ps, po = step(ps, rec[1], params)
                cs, co = core.step(cs, rec[1], params)
            assert tuple(po) == tuple(co), rec
            pt, ct = telemetry(ps, params), core.telemetry(cs, params)
            assert tuple(pt) == tuple(ct), rec
            # the events' text too (a flight computer sends it): a code and an enum member
            # are equal, their reprs are not
            for e in event_ids(po.events):
                assert format_event(e, pt) == format_event(e, ct), (rec, e)
            pv, cv = ccore.state_values(ps), ccore.state_values(cs)
            wrong = [n for n, a, b in zip(names, pv, cv, strict=True) if not _same(a, b)]
            assert not wrong, (rec, wrong)
            checked += 1
    assert checked > 30_000


def test_the_driver_agrees_on_a_short_stream_and_a_difference_is_named() -> None:
    stream = diffkit.random_stream(20_000, seed=11)
    want = diffkit.reference_rows(stream)
    got, done = diffkit.driver_rows(ccore.build("driver"), diffkit.encode(stream))
    assert done.returncode == 0 and done.stderr == b""
    assert diffkit.first_difference(stream, want, got) == ""
    # the diagnostic: one telemetry bit flipped at one frame is found and named
    j = next(i for i, r in enumerate(stream) if r[0] == "frame" and i > 500)
    bent = got.copy()
    bent[j, 4 + diffkit.TELEMETRY_NAMES.index("filtered_mps2")] = np.nextafter(
        bent[j, 4 + diffkit.TELEMETRY_NAMES.index("filtered_mps2")], np.inf)
    text = diffkit.first_difference(stream, want, bent)
    assert text.startswith(f"record {j} (case ") and "filtered_mps2: reference" in text
    assert f"frame tick {stream[j][1].tick}" in text
    short = diffkit.first_difference(stream, want, got[:j])
    assert f"gave {j} rows" in short


@pytest.mark.slow
def test_a_million_frames_are_bit_for_bit_the_references(million) -> None:
    stream, data, want = million
    assert diffkit.frames_in(stream) >= MILLION
    modes = np.unique(want[[r[0] == "frame" for r in stream], 2])
    assert set(modes.tolist()) == {float(m) for m in Mode}
    events = np.bitwise_or.reduce(want[:, 3].astype(np.int64))
    assert all(events >> int(e) & 1 for e in EventId), "an event the stream never raises"
    got, done = diffkit.driver_rows(ccore.build("driver"), data)
    assert done.returncode == 0, done.stderr
    assert diffkit.first_difference(stream, want, got) == ""


@pytest.mark.slow
def test_the_sanitized_build_runs_the_million_frames_clean(million) -> None:
    """AddressSanitizer and UndefinedBehaviorSanitizer, any report fatal: no report, and
    the same rows."""
    stream, data, want = million
    got, done = diffkit.driver_rows(ccore.build("sanitize"), data)
    assert done.returncode == 0 and done.stderr == b"", done.stderr[-2000:]
    assert diffkit.first_difference(stream, want, got) == ""


@pytest.mark.slow
def test_branch_coverage_of_the_million_frames_and_the_tables(million, tmp_path) -> None:
    """gcov over the million frames and 20,000 parameter tables, printed; the rows of the
    counted run are the reference's."""
    stream, data, want = million
    rng = np.random.default_rng(5)
    tables = [diffkit.random_table(rng) for _ in range(20_000)]
    cov, out = ccore.coverage(data + diffkit.encode_tables(tables), tmp_path)
    rows = np.frombuffer(out, dtype=np.float64).reshape(-1, diffkit.ROW)
    assert diffkit.first_difference(stream, want, rows[:len(stream)]) == ""
    assert rows[len(stream):, 0].tolist() == [diffkit.table_status(t) for t in tables]
    for c in cov:
        print(f"{c.file}: lines {c.lines_percent}% of {c.lines}, branches executed "
              f"{c.branches_percent}% of {c.branches}, taken at least once "
              f"{c.taken_percent}%; untaken: {list(c.not_taken)}")
    by_file = {c.file: c for c in cov}
    # what is left untaken is named in docs/flight_software.md (a modulo for a ring whose
    # length changed under it, trigger_sizeof's codes the driver does not ask for)
    assert by_file["trigger.c"].taken_percent >= 94.0
    assert by_file["trigger_params.c"].taken_percent >= 85.0


def test_the_unit_is_freestanding_c99_with_only_its_four_headers(tmp_path) -> None:
    """-ffreestanding -std=c99 -Wall -Wextra -Werror -pedantic compiles it; it includes
    only <math.h>, <stdint.h>, <stdbool.h>, <string.h> and its own headers; its objects
    call nothing but those headers' functions."""
    import shutil
    import subprocess

    allowed = {"math.h", "stdint.h", "stdbool.h", "string.h", "trigger.h", "trigger_table.h"}
    for name in (*ccore.UNIT_SOURCES, *ccore.HEADERS):
        text = (ccore.source_dir() / name).read_text()
        assert set(re.findall(r'#include [<"]([^>"]+)[>"]', text)) <= allowed, name
        assert "malloc" not in text and "free(" not in text, name
        shutil.copy2(ccore.source_dir() / name, tmp_path / name)
    cmd = [ccore.compiler(), *ccore.FLAGS, "-ffreestanding", "-c", *ccore.UNIT_SOURCES]
    done = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, check=False)
    assert done.returncode == 0 and done.stderr == "", done.stderr
    nm = subprocess.run(["nm", "-u", *[f"{n[:-2]}.o" for n in ccore.UNIT_SOURCES]],
                        cwd=tmp_path, capture_output=True, text=True, check=True).stdout
    undefined = {line.split()[-1] for line in nm.splitlines() if line.strip().startswith("U")}
    assert undefined <= {"fabs", "memset", "memcpy", "ceil", "floor", "exp"}, undefined


def test_the_worst_case_stack_is_bounded_by_the_call_graph() -> None:
    """GCC's static frame sizes along the call graph: every frame static (no variable
    arrays), no recursion, a bound per entry point."""
    for entry in ("trigger_step_values", "trigger_step", "trigger_command_values",
                  "trigger_telemetry_values", "trigger_params_compile", "trigger_init"):
        bound, path = ccore.stack_bound(entry)
        assert 0 < bound < 4096 and path[0].startswith(entry), (entry, bound, path)


def test_the_build_command_names_every_unknown_variant_and_exits_2(capsys) -> None:
    assert ccore.main(["build", "bogus", "release", "nope"]) == 2
    err = capsys.readouterr().err
    assert "'bogus', 'nope'" in err and "driver, release, sanitize" in err
    assert ccore.main([]) == 2 and "usage: python -m sim.ccore build" in capsys.readouterr().err
    assert ccore.main(["build", "release"]) == 0
    assert "state 656 bytes" in capsys.readouterr().out

"""Streams for the differential test of the C trigger against the reference.

A stream is a list of records, each ``("params", Params)``, ``("command", tick, code)``
or ``("frame", Inputs)``, fed in order to one trigger (a params record powers it on).
:func:`random_stream` draws cases of the golden kit's kinds and more: every filter
(lengths 1 to 9), 1 to 3 channels, every backup kind, tight and loose expected
windows, NaN, +-inf, out-of-range, stuck, saturated and invalid samples, sign-inverted
sensors, dropped and out-of-order frames, and every command (unknown codes too).

:func:`reference_rows` flies a stream through :func:`flightsw.trigger.step` and
:func:`~flightsw.trigger.handle_command`; :func:`driver_rows` through a build of
``flightsw/c/driver.c``. Both give one row of :data:`ROW` values per record: the four
outputs (or the command's response) and the 26 telemetry values (for a params record,
zeros and the power-on telemetry). :func:`first_difference` names the first record
and field where two runs differ, bit for bit.
"""

from __future__ import annotations

import math
import struct
import subprocess
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from flightsw import (
    Command,
    CommandId,
    Inputs,
    ParameterError,
    Params,
    Telemetry,
    build_params,
    handle_command,
    initial_state,
    step,
    telemetry,
)
from sim.closedloop.onboard_c import params_values

SEED = 20261224
ROW = 30
#: The telemetry values' names in ``trigger_telemetry_values`` order.
TELEMETRY_NAMES = tuple(
    n for f in Telemetry._fields
    for n in ([f"{f}[{i}]" for i in range(3)] if f == "channel_health" else [f]))
FRAME_NAMES = ("deploy", "deploy_reason", "mode", "events", *TELEMETRY_NAMES)
COMMAND_NAMES = ("command", "accepted", "result", "events", *TELEMETRY_NAMES)
FILTERS = ("none", "boxcar", "first_order", "median")
BACKUPS = ("entry_timer", "peak_timer", "sensed_velocity")
#: Command codes drawn: every CommandId and codes no command has.
COMMAND_CODES = (*[int(c) for c in CommandId], 0, 6, 99, -7)

Record = tuple


def random_params(rng: np.random.Generator) -> Params:
    """One random parameter set inside the table's ranges and cross-checks."""
    return build_params(random_params_values(rng))


def random_params_values(rng: np.random.Generator) -> dict[str, object]:
    """The values by name of :func:`random_params`."""
    rate = float(rng.choice([10.0, 20.0, 50.0, 100.0]))
    kind = FILTERS[int(rng.integers(len(FILTERS)))]
    vote_n = int(rng.integers(1, 17))
    onset = float(rng.uniform(5.0, 30.0))
    tight = rng.random() < 0.4
    values = {
        "sample_rate_hz": rate,
        "n_channels": int(rng.integers(1, 4)),
        "valid_min_mps2": float(rng.choice([-3000.0, -50.0])),
        "valid_max_mps2": float(rng.choice([3000.0, 250.0])),
        "stuck_time_s": float(rng.uniform(0.05, 1.0)),
        "disagree_abs_mps2": float(rng.uniform(0.5, 20.0)),
        "disagree_fraction": float(rng.uniform(0.0, 0.3)),
        "disagree_time_s": float(rng.uniform(0.05, 0.6)),
        "filter_kind": kind,
        "filter_length": int(rng.integers(1, 10)),
        "filter_time_constant_s": float(rng.uniform(0.01, 0.5)),
        "onset_threshold_mps2": onset,
        "onset_time_s": float(rng.uniform(0.05, 0.5)),
        "peak_persistence_s": int(rng.integers(1, min(17, rate + 1))) / rate,
        "peak_hysteresis_fraction": float(rng.uniform(0.001, 0.2)),
        "peak_confirm_time_s": int(rng.integers(1, 17)) / rate,
        "min_peak_mps2": float(rng.uniform(onset + 1.0, 120.0)),
        "rise_margin_fraction": float(rng.uniform(0.01, 0.5)),
        "deploy_ratio": float(rng.uniform(0.05, 0.6)),
        "aoa_bias": float(rng.uniform(-0.3, 0.3)),
        "deploy_vote_m": int(rng.integers(1, vote_n + 1)),
        "deploy_vote_n": vote_n,
        "backup_delay_s": float(rng.uniform(2.0, 20.0)),
        "arm_timeout_s": float(rng.uniform(3.0, 30.0)),
        "peak_window_min_s": float(rng.uniform(0.0, 3.0)) if tight else 0.0,
        "peak_window_max_s": float(rng.uniform(3.1, 12.0)) if tight else 1000.0,
        "expected_entry_velocity_mps": float(rng.uniform(200.0, 2000.0)),
        "peak_velocity_loss_min_fraction": float(rng.uniform(0.0, 0.3)) if tight else 0.0,
        "peak_velocity_loss_max_fraction": float(rng.uniform(0.31, 1.0)) if tight else 2.0,
        "backup_kind": BACKUPS[int(rng.integers(len(BACKUPS)))],
        "backup_after_peak_s": float(rng.uniform(0.5, 10.0)),
        "backup_velocity_loss_fraction": float(rng.uniform(0.05, 0.95)),
    }
    return values


#: The lattice of a lattice case's samples and thresholds, m/s^2 (binary fractions and
#: small whole numbers: sums and products of them are exact in a double).
LATTICE_STEPS = (1.0, 5.0, 0.5)


def lattice_params_values(rng: np.random.Generator, q: float) -> dict[str, object]:
    """Parameter values on the lattice ``q`` (m/s^2) with a power-of-two rate, so that
    samples on the lattice meet every threshold exactly (a comparison's boundary: the
    filtered value at the onset, a sample at the range's end, a disagreement of exactly
    the tolerance, the deploy threshold, a velocity loss at the backup's)."""
    values = random_params_values(rng)
    rate = float(rng.choice([16.0, 32.0, 64.0]))
    onset = q * int(rng.integers(4, 12))
    values.update({
        "sample_rate_hz": rate,
        "valid_min_mps2": -q * int(rng.integers(10, 40)),
        "valid_max_mps2": q * int(rng.integers(30, 80)),
        "disagree_abs_mps2": q * int(rng.integers(1, 6)),
        "disagree_fraction": float(rng.choice([0.0, 0.25, 0.5])),
        "onset_threshold_mps2": onset,
        "min_peak_mps2": onset + q * int(rng.integers(1, 10)),
        "peak_hysteresis_fraction": float(rng.choice([0.0625, 0.125, 0.25, 0.5])),
        "rise_margin_fraction": float(rng.choice([0.0625, 0.125, 0.25, 0.5])),
        "deploy_ratio": float(rng.choice([0.125, 0.25, 0.5])),
        "aoa_bias": float(rng.choice([0.0, 0.25, -0.25])),
        "expected_entry_velocity_mps": float(rng.choice([256.0, 512.0, 1024.0])),
        "backup_velocity_loss_fraction": float(rng.choice([0.125, 0.25, 0.5])),
        "peak_persistence_s": int(rng.integers(1, 17)) / rate,
        "peak_confirm_time_s": int(rng.integers(1, 17)) / rate,
        "onset_time_s": int(rng.integers(1, 9)) / rate,
        "stuck_time_s": int(rng.integers(2, 20)) / rate,
        "disagree_time_s": int(rng.integers(1, 10)) / rate,
    })
    if rng.random() < 0.5:  # windows whose edges the peak can land on
        values.update({"peak_window_min_s": int(rng.integers(0, 40)) / rate,
                       "peak_window_max_s": int(rng.integers(41, 120)) / rate,
                       "peak_velocity_loss_min_fraction": float(rng.choice([0.0, 0.125])),
                       "peak_velocity_loss_max_fraction": float(rng.choice([0.25, 0.5]))})
    return values


def random_case(rng: np.random.Generator) -> list[Record]:
    """One power-on, its commands and its frames: a random case, or (a third of them) a
    lattice case whose samples and thresholds lie on one lattice (every comparison's
    boundary reached exactly: :func:`lattice_params_values`)."""
    lattice = rng.random() < 0.35
    q = float(rng.choice(LATTICE_STEPS))
    params = build_params(lattice_params_values(rng, q)) if lattice else random_params(rng)
    n = int(rng.integers(40, 400))
    t = np.arange(n)
    peak = rng.uniform(30.0, 400.0) * (-1.0 if rng.random() < 0.05 else 1.0)
    centre, width = n * rng.uniform(0.15, 0.5), n * rng.uniform(0.03, 0.2)
    base = peak * np.array([math.exp(-(((k - centre) / width) ** 2)) for k in t])
    noise = rng.uniform(0.0, 8.0)
    full_scale = float(rng.uniform(80.0, 3000.0))
    if lattice:
        full_scale = params.valid_max_mps2 - q * int(rng.integers(0, 3))
    stuck = np.full(3, -1)
    records: list[Record] = [("params", params)]
    commands = [(int(rng.integers(0, 10)), int(CommandId.ARM))] if rng.random() < 0.95 else []
    for _ in range(int(rng.integers(0, 5))):
        commands.append((int(rng.integers(0, n)), int(rng.choice(COMMAND_CODES))))
    commands.sort()
    # every draw of the case at once (a per-frame draw costs more than the reference)
    steps = np.where(rng.random(n) > 0.03, 1, rng.integers(-3, 4, n))
    vals_all = base[:, None] + rng.normal(0.0, noise, (n, 3))
    sat_all = (rng.random((n, 3)) < 0.02) | (rng.random(n) < 0.01)[:, None]
    if peak > 0:
        vals_all = np.where(sat_all, np.minimum(vals_all, full_scale), vals_all)
    stuck_start = rng.random((n, 3)) < 0.01
    stuck_len = rng.integers(2, 60, (n, 3))
    nan_at = rng.random((n, 3)) < 0.02
    odd_at = rng.random((n, 3)) < 0.01
    odd = rng.choice([math.inf, -math.inf, 5000.0, -5000.0], (n, 3))
    valid_all = rng.random((n, 3)) > 0.02
    if rng.random() < 0.2:  # a start without data
        valid_all[:int(rng.integers(1, 6))] = False
    if lattice:
        vals_all = np.round(vals_all / q) * q
        at_edge = rng.random((n, 3)) < 0.01
        vals_all[at_edge] = rng.choice([params.valid_min_mps2, params.valid_max_mps2,
                                        params.onset_threshold_mps2], int(at_edge.sum()))
    ci = 0
    last = np.zeros(3)
    # the first tick: 0 (an unset tick is -1), negative, or far on
    tick = int(rng.choice([0, 0, 0, -40, 10**9])) - 1
    for k in range(n):
        tick += int(steps[k])
        while ci < len(commands) and commands[ci][0] <= k:
            records.append(("command", tick, commands[ci][1]))
            ci += 1
        vals = vals_all[k].copy()
        for i in range(3):
            if stuck[i] < 0 and stuck_start[k, i]:
                stuck[i] = stuck_len[k, i]
            if stuck[i] > 0:
                vals[i] = last[i]
                stuck[i] -= 1
            elif stuck[i] == 0:
                stuck[i] = -1
        vals[nan_at[k]] = math.nan
        vals[odd_at[k]] = odd[k][odd_at[k]]
        last = vals
        records.append(("frame", Inputs(tick, (float(vals[0]), float(vals[1]), float(vals[2])),
                                        (bool(valid_all[k, 0]), bool(valid_all[k, 1]),
                                         bool(valid_all[k, 2])),
                                        (bool(sat_all[k, 0]), bool(sat_all[k, 1]),
                                         bool(sat_all[k, 2])))))
    return records


def random_stream(n_frames: int, seed: int = SEED, probes: int = 0) -> list[Record]:
    """Random cases until at least ``n_frames`` frames, after ``probes`` boundary probes
    (:func:`probe_cases`)."""
    rng = np.random.default_rng(seed)
    out: list[Record] = probe_cases(rng, probes) if probes else []
    frames = frames_in(out)
    while frames < n_frames:
        case = random_case(rng)
        frames += sum(1 for r in case if r[0] == "frame")
        out += case
    return out


def random_table(rng: np.random.Generator) -> dict[str, object]:
    """Parameter values by name for ``trigger_params_compile``: a valid random set, often
    with one to three values pushed out of range, off the integers or to a range's open
    end, or a cross-check broken."""
    from flightsw import PARAMETERS

    values: dict[str, object] = dict(random_params_values(rng))
    for _ in range(int(rng.integers(0, 4))):
        p = PARAMETERS[int(rng.integers(len(PARAMETERS)))]
        if p.kind == "choice":
            continue
        lo, hi = float(p.minimum), float(p.maximum)
        values[p.name] = float(rng.choice([
            lo, hi, lo - 1.0, hi + 1.0, 0.5 * (lo + hi) + 0.25, math.nan, math.inf,
            rng.uniform(lo, hi)]))
    return values


def table_status(values: dict[str, object]) -> float:
    """The reference's answer for a table: 0 compiled, -2 refused (``TRIGGER_ERR_PARAMS``)."""
    from flightsw import ParameterError

    try:
        build_params(values)
    except ParameterError:
        return -2.0
    return 0.0


def frames_in(stream: list[Record]) -> int:
    """The number of frame records."""
    return sum(1 for r in stream if r[0] == "frame")


def _telemetry_values(tel: Telemetry) -> list[float]:
    out: list[float] = []
    for v in tel:
        if isinstance(v, tuple):
            out += [float(x) for x in v]
        else:
            out.append(float(v))
    return out


def reference_rows(stream: list[Record]) -> np.ndarray:
    """The reference's row per record."""
    rows = np.zeros((len(stream), ROW))
    state = params = None
    for j, rec in enumerate(stream):
        if rec[0] == "params":
            params = rec[1]
            state = initial_state(params)
            head = [0.0, 0.0, 0.0, 0.0]
        elif rec[0] == "command":
            state, r = handle_command(state, Command(rec[1], rec[2]), params)
            head = [float(r.command), float(r.accepted), float(r.result), float(r.events)]
        else:
            state, o = step(state, rec[1], params)
            head = [float(o.deploy), float(o.deploy_reason), float(o.mode), float(o.events)]
        rows[j] = head + _telemetry_values(telemetry(state, params))
    return rows


def encode_tables(tables: list[dict[str, object]]) -> bytes:
    """The driver's input for parameter tables (its record 4)."""
    from sim.ccore import raw_values

    return b"".join(struct.pack("=q32d", 4, *raw_values(t)) for t in tables)


def encode(stream: list[Record]) -> bytes:
    """The driver's input (``flightsw/c/driver.c``)."""
    parts: list[bytes] = []
    for rec in stream:
        if rec[0] == "params":
            parts.append(struct.pack("=q33d", 1, *params_values(rec[1])))
        elif rec[0] == "command":
            parts.append(struct.pack("=qqq", 2, rec[1], rec[2]))
        else:
            i = rec[1]
            flags = sum(1 << c for c in range(3) if i.valid[c]) + sum(
                8 << c for c in range(3) if i.saturated[c])
            parts.append(struct.pack("=qq3dq", 3, i.tick, *i.accel_mps2, flags))
    return b"".join(parts)


def driver_rows(driver: Path, data: bytes, args: tuple[str, ...] = (),
                timeout: float = 600.0) -> tuple[np.ndarray, subprocess.CompletedProcess]:
    """A driver build's rows for an encoded stream, and its completed process."""
    done = subprocess.run([str(driver), *args], input=data, capture_output=True,
                          timeout=timeout, check=False)
    rows = np.frombuffer(done.stdout, dtype=np.float64)
    return rows.reshape(-1, ROW) if rows.size % ROW == 0 else rows.reshape(0, ROW), done


def _state_columns(dtype: np.dtype, prefix: str = "") -> list[tuple[str, tuple]]:
    out: list[tuple[str, tuple]] = []
    for name in dtype.names:
        sub, _ = dtype.fields[name][:2]
        if sub.names:
            out += [(f"{name}.{n}", (name, *path)) for n, path in _state_columns(sub)]
        elif sub.shape:
            out += [(f"{name}[{i}]", (name, i)) for i in range(sub.shape[0])]
        else:
            out.append((name, (name,)))
    return out


def state_matrix(states: np.ndarray) -> np.ndarray:
    """C states (a structured array of ``trigger_state_t``) as one float64 column per
    field, in :func:`sim.ccore.state_values` order."""
    cols = []
    for _, path in _state_columns(states.dtype):
        x = states
        for p in path:
            x = x[p] if isinstance(p, str) else x[..., p]
        cols.append(np.asarray(x, dtype=np.float64))
    return np.stack(cols, axis=1)


def reference_states(stream: list[Record]) -> np.ndarray:
    """The reference's whole state after each record, flattened (:func:`state_matrix`'s
    columns; a table record repeats the state before it)."""
    from sim.ccore import state_values

    rows: list[list[float]] = []
    state = params = None
    for rec in stream:
        if rec[0] == "params":
            params = rec[1]
            state = initial_state(params)
        elif rec[0] == "command":
            state, _ = handle_command(state, Command(rec[1], rec[2]), params)
        elif rec[0] == "frame":
            state, _ = step(state, rec[1], params)
        rows.append([float(v) for v in state_values(state)])
    return np.array(rows)


def driver_rows_and_states(driver: Path, data: bytes, timeout: float = 600.0
                           ) -> tuple[np.ndarray, np.ndarray, subprocess.CompletedProcess]:
    """A driver's rows and states (``--state``) for an encoded stream."""
    from sim.ccore import CState

    done = subprocess.run([str(driver), "--state"], input=data, capture_output=True,
                          timeout=timeout, check=False)
    dtype = np.dtype([("row", np.float64, (ROW,)), ("state", np.dtype(CState))])
    usable = len(done.stdout) // dtype.itemsize * dtype.itemsize
    both = np.frombuffer(done.stdout[:usable], dtype=dtype)
    return np.ascontiguousarray(both["row"]), state_matrix(both["state"]), done


def first_difference(stream: list[Record], expected: np.ndarray, got: np.ndarray) -> str:
    """"" when the two are equal bit for bit; else the first differing record and field."""
    if expected.shape != got.shape:
        n = min(len(expected), len(got))
        head = first_difference(stream[:n], expected[:n], got[:n])
        return head or (f"the C run gave {len(got)} rows for {len(expected)} records "
                        f"(it stopped after record {n})")
    differs = expected.view(np.int64) != got.view(np.int64)
    bad = np.flatnonzero(differs.any(axis=1))
    if bad.size == 0:
        return ""
    j = int(bad[0])
    rec = stream[j]
    case = sum(1 for r in stream[:j + 1] if r[0] == "params")
    names = COMMAND_NAMES if rec[0] == "command" else FRAME_NAMES
    fields = [f"{names[c]}: reference {expected[j, c]!r}, C {got[j, c]!r}"
              for c in np.flatnonzero(differs[j])]
    what = (f"frame tick {rec[1].tick} {tuple(rec[1])}" if rec[0] == "frame" else
            f"command {rec[2]} at tick {rec[1]}" if rec[0] == "command" else "power-on")
    return (f"record {j} (case {case}, {what}) differs in {len(fields)} field(s) "
            f"[{bad.size} records differ in all]:\n  " + "\n  ".join(fields))


def cases(stream: list[Record]) -> Iterator[list[Record]]:
    """The stream split at its params records."""
    start = 0
    for j in range(1, len(stream) + 1):
        if j == len(stream) or stream[j][0] == "params":
            yield stream[start:j]
            start = j


# ---- boundary probes: cases whose parameters put a comparison at exact equality ------


def _fly(case: list[Record]) -> list:
    """The reference's state after each record of a case."""
    states = []
    state = params = None
    for rec in case:
        if rec[0] == "params":
            params = rec[1]
            state = initial_state(params)
        elif rec[0] == "command":
            state, _ = handle_command(state, Command(rec[1], rec[2]), params)
        else:
            state, _ = step(state, rec[1], params)
        states.append(state)
    return states


def probe_cases(rng: np.random.Generator, n: int) -> list[Record]:
    """Cases built from a lattice case flown by the reference, each with one parameter
    set to the value the flight reached, so that the guard compares equal values: the
    peak's time and sensed velocity loss at each window's edge, the sensed-velocity
    backup's threshold at a loss the flight reached, and a sample exactly at the spike
    line above the held peak, and samples exactly at the deploy threshold."""
    out: list[Record] = []
    made = 0
    while made < n:
        q = float(rng.choice(LATTICE_STEPS))
        values = lattice_params_values(rng, q)
        values.update({"peak_window_min_s": 0.0, "peak_window_max_s": 1000.0,
                       "peak_velocity_loss_min_fraction": 0.0,
                       "peak_velocity_loss_max_fraction": 2.0,
                       "backup_kind": "sensed_velocity",
                       "backup_velocity_loss_fraction": 0.999999, "backup_delay_s": 1000.0,
                       "arm_timeout_s": 1000.0})
        case = random_case(rng)
        case = [("params", build_params(values)), *case[1:]]
        states = _fly(case)
        rate = float(values["sample_rate_hz"])
        ve = float(values["expected_entry_velocity_mps"])
        passed = next((j for j, s in enumerate(states) if int(s.mode) == 3), None)
        if passed is None:
            continue
        s = states[passed]
        after = s.peak.peak_tick - s.entry_tick
        dv = s.peak.peak_velocity_loss_mps
        tracking = [st.peak.velocity_loss_mps for st in states
                    if int(st.mode) in (2, 3) and 0.0 < st.peak.velocity_loss_mps < 0.99 * ve]
        edits = [{"peak_window_max_s": after / rate}, {"peak_window_min_s": after / rate},
                 {"peak_velocity_loss_max_fraction": dv / ve},
                 {"peak_velocity_loss_min_fraction": dv / ve}]
        if tracking:
            edits.append({"backup_velocity_loss_fraction": tracking[len(tracking) // 2] / ve})
        for edit in edits:
            try:
                out += [("params", build_params({**values, **edit})), *case[1:]]
            except ParameterError:  # a window that would close (min not below max)
                continue
        # a sample exactly on the spike line, one channel, unfiltered
        spike = {**values, "n_channels": 1, "filter_kind": "none"}
        spike_case = [("params", build_params(spike)), *case[1:]]
        st = _fly(spike_case)
        j = next((i for i, x in enumerate(st) if int(x.mode) == 3 and spike_case[i][0] ==
                  "frame"), None)
        if j is not None and j + 1 < len(spike_case):
            pk = st[j].peak
            line = max(pk.held_peak_mps2, pk.sat_floor_mps2) * (
                1.0 + spike_case[0][1].peak_hysteresis_fraction)
            tick = spike_case[j][1].tick
            frames = [("frame", Inputs(tick + 1 + i, (line, line, line), (True,) * 3,
                                       (False,) * 3)) for i in range(3)]
            out += [*spike_case[:j + 1], *frames]
            # and samples exactly at the deploy threshold (factor x the peak held)
            at = spike_case[0][1].deploy_threshold_factor * max(pk.held_peak_mps2,
                                                                pk.sat_floor_mps2)
            frames = [("frame", Inputs(tick + 1 + i, (at, at, at), (True,) * 3,
                                       (False,) * 3)) for i in range(20)]
            out += [*spike_case[:j + 1], *frames]
        made += 1
    return out

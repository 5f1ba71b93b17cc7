"""Digests of what the trigger and the closed loop produce, for golden comparisons.

``python tests/golden/goldenkit.py`` records them into ``trigger_golden.json``
beside this file; the tests in this folder recompute them and compare. Recorded
at commit 6b3d1f9, before the trigger became named stages and the three closed
loops became one, so a refactor that changes any output bit fails here.

The trigger digests were re-recorded on 2026-12-17 from commit 6b3d1f9's
``flightsw`` with the pulse computed by scalar ``math.exp``: the first
recording used numpy's vectorised exp, which is machine-dependent (AVX-512),
and failed on a machine without it for a reason that had nothing to do with the
trigger. The scenario and JSBSim digests are as first recorded.

The trigger digests were re-recorded again on 2026-12-19 (issue 18) for one
deliberate change: the first-order filter with ``filter_length = 1`` passed every
sample through unfiltered (it re-seeded itself each tick) and now filters. Of the
1,000 groups, the 768 that changed all hold a first-order sequence (every first-order
sequence here has that one-sample window); the 230 without one, and the 2 whose
first-order sequences came out the same, are bit for bit as recorded. A second
change the same day: an INHIBIT or RELEASE_INHIBIT accepted while ARMED re-armed the
trigger (arm time, faults, votes and voted-out channels reset) and no longer does; the
225 groups that changed all hold such a command, the other 775 are as recorded before
it (24 of them hold one that changed nothing). A third: a rise after the peak that
lasted the persistence window was reported as a rejected spike on the sample that made
it the held peak (SPIKE fault latched, counter up); one group changed, and it holds a
held peak rising after peak passed (19 groups hold one; 18 came out the same).

Only public outputs are digested (each tick's Outputs and telemetry frame, each
command's response; each scenario's outcome, event log and history), so the
State's internal layout may change freely. Floats go in as ``repr`` (exact round
trip).
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
from pathlib import Path

import numpy as np

from flightsw import (
    Command,
    CommandId,
    Inputs,
    build_params,
    handle_command,
    initial_state,
    telemetry,
)
from flightsw import step as fsw_step

GOLDEN = Path(__file__).with_name("trigger_golden.json")
SEED = 20261215
N_SEQUENCES = 10_000
GROUP = 10  # sequences per stored digest
KINDS = (("none", 1), ("boxcar", 5), ("median", 5), ("median", 4), ("first_order", 1),
         ("boxcar", 9), ("median", 9))


def random_case(rng: np.random.Generator) -> tuple[object, list[Inputs], list[tuple[int, int]]]:
    """One random parameter set, frame sequence and command list."""
    kind, length = KINDS[int(rng.integers(len(KINDS)))]
    n = int(rng.integers(40, 220))
    rate = float(rng.choice([10.0, 20.0, 50.0]))
    params = build_params({
        "sample_rate_hz": rate,
        "n_channels": int(rng.integers(1, 4)),
        "filter_kind": kind, "filter_length": length,
        "onset_threshold_mps2": float(rng.uniform(5.0, 30.0)),
        "onset_time_s": float(rng.uniform(0.05, 0.5)),
        "peak_persistence_s": int(rng.integers(1, min(17, rate + 1))) / rate,
        "peak_hysteresis_fraction": float(rng.uniform(0.0, 0.2)),
        "peak_confirm_time_s": int(rng.integers(1, min(17, rate + 1))) / rate,
        "min_peak_mps2": float(rng.uniform(31.0, 120.0)),
        "deploy_ratio": float(rng.uniform(0.05, 0.6)),
        "aoa_bias": float(rng.uniform(0.0, 0.3)),
        "deploy_vote_m": 2, "deploy_vote_n": 3,
        "backup_delay_s": float(rng.uniform(2.0, 20.0)),
        "arm_timeout_s": float(rng.uniform(3.0, 30.0)),
        "stuck_time_s": float(rng.uniform(0.2, 1.0)),
        "disagree_time_s": float(rng.uniform(0.1, 0.6)),
        "peak_window_min_s": 0.0, "peak_window_max_s": 1000.0,
        "peak_velocity_loss_min_fraction": 0.0, "peak_velocity_loss_max_fraction": 2.0,
    })
    t = np.arange(n)
    peak = rng.uniform(30.0, 300.0)
    centre, width = n * rng.uniform(0.2, 0.5), n * rng.uniform(0.05, 0.2)
    # scalar libm exp, not numpy's: numpy dispatches float64 exp to an AVX-512 kernel
    # where the CPU has one, which differs from libm in the last bit, and the recording
    # must not depend on the machine (it did until re-recorded, see the module docstring)
    base = peak * np.array([math.exp(-(((k - centre) / width) ** 2)) for k in t])
    inputs = []
    for k in range(n):
        vals = base[k] + rng.normal(0.0, rng.uniform(0.0, 8.0), 3)
        vals[rng.random(3) < 0.03] = math.nan
        vals[rng.random(3) < 0.02] = rng.choice([-4000.0, 4000.0, math.inf])
        if rng.random() < 0.02:
            vals[int(rng.integers(3))] = vals[(int(rng.integers(3)) + 1) % 3]  # stuck-like
        valid = tuple(bool(v) for v in rng.random(3) > 0.03)
        sat = tuple(bool(v) for v in rng.random(3) < 0.02)
        inputs.append(Inputs(k, tuple(float(v) for v in vals), valid, sat))
    commands = [(int(rng.integers(0, 10)), int(CommandId.ARM))]
    for cmd in CommandId:
        if rng.random() < 0.12:
            commands.append((int(rng.integers(0, n)), int(cmd)))
    commands.sort()
    return params, inputs, commands


def trace_digest(step_fn, cmd_fn, params, inputs, commands) -> str:
    """sha256 of every command response, Outputs and telemetry frame of one sequence."""
    h = hashlib.sha256()
    s = initial_state(params)
    ci = 0
    for i in inputs:
        while ci < len(commands) and commands[ci][0] <= i.tick:
            s, r = cmd_fn(s, Command(i.tick, commands[ci][1]), params)
            h.update(repr(tuple(r)).encode())
            ci += 1
        s, o = step_fn(s, i, params)
        h.update(repr((tuple(o), tuple(telemetry(s, params)))).encode())
    return h.hexdigest()


def trigger_digests(step_fn, cmd_fn, n: int = N_SEQUENCES) -> list[str]:
    """One digest per :data:`GROUP` random sequences (the first ``n``)."""
    rng = np.random.default_rng(SEED)
    out = []
    group = hashlib.sha256()
    for i in range(n):
        group.update(trace_digest(step_fn, cmd_fn, *random_case(rng)).encode())
        if (i + 1) % GROUP == 0:
            out.append(group.hexdigest()[:32])
            group = hashlib.sha256()
    return out


def scenario_digests() -> dict[str, str]:
    """sha256 of each scenario file's outcome, event log and history (interpreted run)."""
    from sim.closedloop.flight import run
    from sim.closedloop.scenario import available_scenarios, load_scenario

    out = {}
    for name in available_scenarios():
        out[name] = result_digest(run(load_scenario(name), history=True))
    return out


#: Verdicts added after the recording (issue 16: the canopy's inflation floor): new
#: checks of the same flight, left out of the digest so every recorded bit still counts.
VERDICTS_ADDED_SINCE = frozenset({"min_dynamic_pressure_pa"})
#: Result fields and history columns added after the recording (issue 17: the settings
#: flown, the vehicle/atmosphere/entry named, flight-path angle, Mach and q per tick):
#: records of the same flight, left out of the digest likewise.
FIELDS_ADDED_SINCE = frozenset({"overrides", "vehicle", "atmosphere", "entry_velocity_mps",
                                "entry_flight_path_angle_deg", "entry_altitude_m",
                                # issue 28: the entry in both frames, the sensor source
                                "entry_state", "sensor_source", "model",
                                "deploy_position",
                                # issue 28: the site's ground and the deploy above it
                                "site_elevation_m", "deploy_altitude_above_ground_m",
                                # issue 32: the trigger's code that flew
                                "fsw_core"})
HISTORY_ADDED_SINCE = frozenset({"flight_path_angle_rad", "mach", "dynamic_pressure_pa",
                                 # issue 28: the ground distance and the track on the globe
                                 "downrange_m", "latitude_deg", "longitude_deg", "heading_deg"})


def result_digest(r) -> str:
    """sha256 of a RunResult's JSON fields and its history arrays (less what was added
    since the recording: :data:`VERDICTS_ADDED_SINCE`, :data:`FIELDS_ADDED_SINCE`,
    :data:`HISTORY_ADDED_SINCE`)."""
    h = hashlib.sha256()
    d = {k: v for k, v in r.as_dict().items() if k not in FIELDS_ADDED_SINCE}
    d["verdicts"] = [v for v in d["verdicts"] if v["name"] not in VERDICTS_ADDED_SINCE]
    h.update(json.dumps(d, sort_keys=True, default=repr).encode())
    for key in sorted(set(r.history or {}) - HISTORY_ADDED_SINCE):
        h.update(key.encode())
        h.update(np.ascontiguousarray(r.history[key]).tobytes())
    return h.hexdigest()


#: Scenarios also flown with JSBSim as the plant for the golden record.
JSBSIM_SCENARIOS = ("F1", "F5")


def jsbsim_digests() -> dict[str, str]:
    """:func:`result_digest` of :data:`JSBSIM_SCENARIOS` flown on JSBSim."""
    from sim.closedloop.scenario import load_scenario
    from sim.jsbsim.plant import run_jsbsim

    return {name: result_digest(run_jsbsim(load_scenario(name))) for name in JSBSIM_SCENARIOS}


def main() -> int:
    golden = {
        "recorded_at": sys.argv[1] if len(sys.argv) > 1 else "",
        "seed": SEED, "sequences": N_SEQUENCES, "group": GROUP,
        "trigger": trigger_digests(fsw_step, handle_command),
        "scenarios": scenario_digests(),
        "jsbsim": jsbsim_digests(),
    }
    GOLDEN.write_text(json.dumps(golden, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

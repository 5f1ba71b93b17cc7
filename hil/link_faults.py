"""The fault scenarios (docs/hil.md) that need the links: F11 over a real link, F14, F15.

Each oracle runs the real processes (``chute fsw`` as a child, loopback UDP or
a pty pair) and returns :class:`sim.closedloop.fault_scenarios.Check` rows, as the in-process
scenarios of :mod:`sim.closedloop.fault_scenarios` do; ``chute scenario`` lists and runs both.
"""

from __future__ import annotations

import json
import os
import signal
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hil.endpoint import Endpoint
from hil.links import open_link
from hil.mavlink import FC_SYSTEM_ID, MAV, SIM_COMPONENT_ID, SIM_SYSTEM_ID, AllowList, Codec
from hil.netem import Impairment
from hil.replay import replay_compare
from hil.sil import SIM_ACCEPTS, SilOptions, run_sil
from hil.simulator import SimOptions, simulate
from hil.tlog import read_tlog
from sim.closedloop.fault_scenarios import Check
from sim.closedloop.flight import run
from sim.closedloop.scenario import Scenario, load_scenario


def _check(name: str, expected: str, got: Any, passed: bool) -> Check:
    return Check(name, expected, str(got), bool(passed))


def _f11_link() -> list[Check]:
    """F11 over the links: lockstep over UDP and real time over a pty pair (5x)."""
    sc = load_scenario("F11")
    ref = run(sc)
    sil, record = run_sil(sc, SilOptions())
    checks = [
        _check("lockstep over UDP: deploy tick equals the in-process run", str(ref.deploy_tick),
               sil.deploy_tick, sil.deploy_tick == ref.deploy_tick),
        _check("lockstep: frames the scenario drops are never sent", "148",
               record["simulator"]["dropped_by_scenario"],
               record["simulator"]["dropped_by_scenario"] == 148),
    ]
    report, plant_tick = _f11_real_time(sc)
    return checks + real_time_checks(report, plant_tick, ref.deploy_tick, sc.fsw)


@dataclass(frozen=True)
class DecisionTiming:
    """How a real-time flight computer's deploy decision met the host's timing.

    ``sample_tick`` is the sensor tick of the newest sample it decided on and
    ``fc_tick`` its own clock's tick then; ``lost`` counts the samples of the
    decision window (the vote window and the filter before it) that the host's
    timing took from the trigger (a frame superseded before use, a tick slipped),
    and ``stall`` the ticks slipped at the deciding step itself.
    """

    sample_tick: int | None
    fc_tick: int | None
    lost: int
    stall: int


def decision_timing(report: dict[str, Any], params: Any) -> DecisionTiming:
    """:class:`DecisionTiming` of a flight computer's report (``FlightComputer.report``)."""
    tick = report.get("deploy_tick")
    if tick is None:
        return DecisionTiming(None, None, 0, 0)
    window = params.deploy_vote_n + params.filter_length
    lo = tick - window
    late = {e["tick"] for e in report["fc_events"]
            if e["name"] == "LATE_FRAME" and lo <= e["tick"] <= tick}
    slipped = {e["tick"]: e["ticks"] for e in report["fc_events"]
               if e["name"] == "CYCLE_SLIP" and lo <= e["tick"] <= tick}
    return DecisionTiming(report.get("deploy_sample_tick"), tick,
                          len(late) + sum(slipped.values()), slipped.get(tick, 0))


def real_time_checks(report: dict[str, Any], plant_tick: int | None, ref_tick: int,
                     params: Any) -> list[Check]:
    """The real-time oracle of F11, bounded by what the code guarantees on a shared host.

    The flight computer's own tick carries the phase between its clock and the
    sensor's (where its clock started), which a scheduling stall at the first
    frame shifts by ticks: the decision is judged on the sample it was made on.
    That sample is within one period of the in-process deploy tick, plus one for
    each sample of the decision window the host's timing took away (counted by the
    flight computer as late frames and slipped ticks); the plant acts on it after
    the sample was sent (causality) and within two periods of it, plus any ticks
    the deciding step itself slipped.
    """
    t = decision_timing(report, params)
    s = t.sample_tick
    lag = None if s is None or plant_tick is None else plant_tick - s
    return [
        _check("real time (5x): the deploy is decided on a sample within 1 period of the "
               "in-process deploy tick, plus one per sample of the decision window the "
               "host's timing took (late frames, slipped ticks)",
               f"{ref_tick} +- {1 + t.lost}",
               f"sample {s} (flight computer tick {t.fc_tick}, {t.lost} lost)",
               s is not None and abs(s - ref_tick) <= 1 + t.lost),
        _check("real time: the plant acts on the deploy after its sample and within 2 periods "
               "of it, plus the ticks the deciding step slipped", f"0..{2 + t.stall} ticks",
               lag, lag is not None and 0 <= lag <= 2 + t.stall),
    ]


def _f11_real_time(sc: Scenario) -> tuple[dict[str, Any], int | None]:
    """One real-time run over a pty pair at 5x: the computer's report and the plant's deploy
    tick."""
    with tempfile.TemporaryDirectory(prefix="chute-f11-") as tmp:
        pty = Path(tmp) / "fc.pty"
        env = dict(os.environ)
        root = str(Path(__file__).resolve().parent.parent)
        env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH")
                                    else "")
        fc = subprocess.Popen(
            [sys.executable, "-m", "chute", "fsw", "--link", f"pty:{pty}", "--real-time",
             "--speed", "5", "--json", "--max-run-s", "120", "--gcs", "udpout:127.0.0.1:9"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        try:
            for _ in range(400):
                if pty.is_symlink():
                    break
                time.sleep(0.05)
            link = open_link(f"{pty}:921600", "pty")
            ep = Endpoint(link, Codec(SIM_SYSTEM_ID, SIM_COMPONENT_ID),
                          AllowList(SIM_ACCEPTS, frozenset({FC_SYSTEM_ID})))
            hil = simulate(sc, ep, SimOptions(real_time=True, speed=5.0))
            link.close()
        finally:
            fc.send_signal(signal.SIGINT)
            out, _err = fc.communicate(timeout=30)
    report = json.loads(out) if fc.returncode == 0 and out.strip() else {
        "deploy_tick": None, "fc_events": []}
    return report, hil.outcome.deploy_tick


def _f14() -> list[Check]:
    """F14: bursty loss and reordering toward the ground change no decision."""
    sc = load_scenario("nominal")
    clean, _ = run_sil(sc, SilOptions())
    faulty, record = run_sil(sc, SilOptions(telemetry_faults=Impairment(
        p_good_to_bad=0.05, p_bad_to_good=0.3, loss_in_bad=0.9, reorder=0.1)))
    ground = record["ground"]
    relay = record["telemetry_link"]
    return [
        _check("same deploy tick with and without telemetry-link faults",
               str(clean.deploy_tick), faulty.deploy_tick,
               faulty.deploy_tick == clean.deploy_tick),
        _check("every field of the result unchanged", "equal", "equal" if
               faulty.as_dict() == clean.as_dict() else "different",
               faulty.as_dict() == clean.as_dict()),
        _check("the link lost and reordered datagrams", "> 0 each",
               f"dropped {relay['dropped']}, reordered {relay['reordered']}",
               relay["dropped"] > 0 and relay["reordered"] > 0),
        _check("the ground counts the gaps", "> 0",
               f"{ground['sequence_gaps']} gaps, {ground['packets_lost']} lost",
               ground["sequence_gaps"] > 0 and ground["packets_lost"] > 0),
    ]


def _f15() -> list[Check]:
    """F15: a recorded SIL run replays bit-identically at any speed; a change is caught."""
    sc = load_scenario("F6")
    ref = run(sc)
    with tempfile.TemporaryDirectory(prefix="chute-f15-") as tmp:
        log = Path(tmp) / "f6.tlog"
        run_sil(sc, SilOptions(tlog=log))
        fast = replay_compare(log)
        paced = replay_compare(log, speed=400.0)
        tampered = Path(tmp) / "tampered.tlog"
        flipped_tick = flip_one_deploy_output(log, tampered)
        caught = replay_compare(tampered)
    diff = caught.first_difference or {}
    return [
        _check("every output equal, as fast as possible", "identical",
               f"{fast.outputs_compared} outputs, first difference {fast.first_difference}",
               fast.identical),
        _check("every output equal, paced at 400x", "identical",
               f"{paced.outputs_compared} outputs", paced.identical
               and paced.outputs_compared == fast.outputs_compared),
        _check("the replayed deploy tick is the in-process one", str(ref.deploy_tick),
               fast.deploy_tick, fast.deploy_tick == ref.deploy_tick),
        _check("one flipped deploy output in the log is reported at its tick",
               f"HIL_ACTUATOR_CONTROLS.controls at tick {flipped_tick}",
               f"{diff.get('message')}.{diff.get('field')} at tick {diff.get('tick')}",
               diff.get("tick") == flipped_tick and diff.get("field") == "controls"),
    ]


def flip_one_deploy_output(src: Path, dst: Path, pick: int = 3000) -> int:
    """Copy a log with the ``pick``-th deploy output inverted (a valid, re-packed packet)."""
    data = bytearray()
    n = 0
    tick = -1
    for r in read_tlog(src):
        pkt = r.packet
        m = r.message
        if m.get_type() == "HIL_ACTUATOR_CONTROLS":
            if n == pick:
                controls = list(m.controls)
                controls[0] = 1.0 - controls[0]
                codec = Codec(m.get_srcSystem(), m.get_srcComponent())
                codec.mav.seq = m.get_seq()
                pkt = codec.pack(MAV.MAVLink_hil_actuator_controls_message(
                    m.time_usec, controls, m.mode, m.flags))
                tick = round(m.time_usec / 10_000)
            n += 1
        data += struct.pack(">Q", r.stamp_us) + pkt
    dst.write_bytes(bytes(data))
    return tick


#: id -> (title, oracle)
LINK_CASES: dict[str, tuple[str, Callable[[], list[Check]]]] = {
    "F11-link": ("timing faults over the links: lockstep UDP and real-time serial (pty, 5x)",
                 _f11_link),
    "F14": ("Huygens relay: bursty loss and reordering on the telemetry link", _f14),
    "F15": ("replay: a recorded SIL run into a fresh flight computer, at any speed", _f15),
}


def run_link_case(case_id: str) -> dict[str, Any]:
    """Run a link scenario's oracle: ``{id, title, passed, checks}``."""
    title, oracle = LINK_CASES[case_id]
    checks = oracle()
    return {"id": case_id, "title": title, "passed": all(c.passed for c in checks),
            "checks": [c.as_dict() for c in checks]}

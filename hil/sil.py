"""Software-in-the-loop: the flight-computer process and the simulator on loopback.

:func:`run_sil` starts ``chute fsw`` as a child process with the scenario's
parameter set, flies the simulator against it in lockstep over UDP, stops the
child (SIGINT) and merges the two records into the :class:`RunResult` that
``chute run`` reports: the plant side from the simulator, the flight-software
side (events, faults, counters, deploy reason) from the flight computer's own
report. The two deploy ticks must agree; anything else is an error.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from flightsw.trigger import Readout
from hil.endpoint import Endpoint
from hil.flight_computer import summary_codes
from hil.links import open_link
from hil.mavlink import (
    FC_SYSTEM_ID,
    SIM_COMPONENT_ID,
    SIM_SYSTEM_ID,
    AllowList,
    Codec,
    ids_of,
)
from hil.netem import GroundMonitor, ImpairedRelay, Impairment
from hil.simulator import SimOptions, simulate
from sim.closedloop.eventlog import EVENT_COLUMNS
from sim.closedloop.flight import RunResult, result_from_outcome
from sim.closedloop.loop import HISTORY_COLUMNS
from sim.closedloop.scenario import Scenario

#: What the simulator accepts from the flight computer.
SIM_ACCEPTS = ids_of(("HIL_ACTUATOR_CONTROLS", "COMMAND_ACK", "PARAM_VALUE", "HEARTBEAT",
                      "STATUSTEXT"))


class SilError(RuntimeError):
    """The flight-computer process failed or disagreed with the simulator."""


@dataclass
class SilOptions:
    """How to run SIL."""

    gcs_url: str = "udpout:127.0.0.1:14550"
    tlog: Path | None = None
    #: replace an existing ``tlog`` file (the flight computer refuses one otherwise)
    overwrite_tlog: bool = False
    signing_key_file: Path | None = None
    telemetry_faults: Impairment | None = None
    reply_timeout_s: float = 0.05
    #: keep the per-tick history: the plant's from the simulator, the trigger's readout
    #: from the flight computer (``--record-readout``)
    history: bool = False
    #: the flight computer's trigger code: ``"python"`` or ``"c"`` (``chute fsw --core``)
    fsw_core: str = "python"


def free_udp_port() -> int:
    """A loopback UDP port free at the moment of asking."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def write_params_toml(values: dict[str, Any], path: Path) -> None:
    """A flight-software parameter file (``configs/fsw`` format) of ``values``."""
    lines = ['description = "written by chute sil from the scenario\'s parameter set"']
    for k, v in sorted(values.items()):
        lines.append(f"{k} = {json.dumps(v) if isinstance(v, str) else repr(v)}")
    path.write_text("\n".join(lines) + "\n")


def run_sil(scenario: Scenario, options: SilOptions) -> tuple[RunResult, dict[str, Any]]:
    """Fly a scenario with the flight software in its own process.

    Returns
    -------
    (RunResult, dict)
        The run as ``chute run`` reports it, and the SIL record (simulator
        stats, the flight computer's counters and link statistics).
    """
    key = None
    if options.signing_key_file is not None:
        from hil.mavlink import load_signing_key

        key = load_signing_key(options.signing_key_file)
    port = free_udp_port()
    relay = monitor = None
    gcs_url = options.gcs_url
    with tempfile.TemporaryDirectory(prefix="chute-sil-") as tmp:
        params = Path(tmp) / "fsw.toml"
        write_params_toml(scenario.fsw_values, params)
        if options.telemetry_faults is not None:
            monitor = GroundMonitor(key)
            relay = ImpairedRelay(("127.0.0.1", monitor.port), options.telemetry_faults)
            gcs_url = f"udpout:127.0.0.1:{relay.port}"
        cmd = [sys.executable, "-m", "chute", "fsw", "--link", f"udpin:127.0.0.1:{port}",
               "--gcs", gcs_url, "--params", str(params), "--core", options.fsw_core,
               "--json"]
        if options.tlog is not None:
            cmd += ["--tlog", str(options.tlog)]
            if options.overwrite_tlog:
                cmd.append("--overwrite-tlog")
        if options.signing_key_file is not None:
            cmd += ["--signing-key", str(options.signing_key_file)]
        if options.history:
            cmd.append("--record-readout")
        env = dict(os.environ)
        root = str(Path(__file__).resolve().parent.parent)
        env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH")
                                    else "")
        child = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 env=env, text=True)
        link = open_link(f"udpout:127.0.0.1:{port}", "sil simulator link")
        try:
            endpoint = Endpoint(link, Codec(SIM_SYSTEM_ID, SIM_COMPONENT_ID, key),
                                AllowList(SIM_ACCEPTS, frozenset({FC_SYSTEM_ID})))
            if relay is not None:
                relay.start()
                monitor.start()
            try:
                sim = simulate(scenario, endpoint, SimOptions(
                    reply_timeout_s=options.reply_timeout_s), history=options.history)
            except Exception:
                child.kill()
                _, err = child.communicate(timeout=10)
                if child.returncode not in (0, -9, None) and err:
                    raise SilError(f"flight computer failed:\n{err.strip()}") from None
                raise
            child.send_signal(signal.SIGINT)
            try:
                out, err = child.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                child.kill()
                raise SilError("the flight computer did not stop within 30 s") from None
        finally:
            link.close()
            if relay is not None:
                relay.stop()
            if monitor is not None:
                monitor.stop()
        if child.returncode != 0:
            raise SilError(f"flight computer exited {child.returncode}:\n{err.strip()}")
        try:
            report = json.loads(out)
        except json.JSONDecodeError:
            raise SilError(f"flight computer printed no report:\n{out[:500]}{err[:500]}"
                           ) from None
    result = merge(scenario, sim.outcome, report)
    if options.history and sim.history is not None:
        result = replace(result, history=merge_history(sim.history, sim.outcome.last_tick,
                                                       report.get("readout", {})))
    record = {"simulator": sim.stats.as_dict(), "simulator_link": sim.link,
              "flight_computer": report["counters"], "flight_computer_links": report["links"],
              "fc_events": report["fc_events"]}
    if relay is not None and monitor is not None:
        record["ground"] = monitor.summary()
        record["telemetry_link"] = relay.summary()
    if options.tlog is not None:
        record["tlog"] = str(options.tlog)
        record["tlog_records"] = report.get("tlog_records")
        record["tlog_failures"] = report.get("tlog_failures")
    return result, record


def merge(scenario: Scenario, plant: Any, report: dict[str, Any]) -> RunResult:
    """The RunResult of the plant's outcome and the flight computer's report."""
    fc_tick = report["deploy_tick"]
    if (fc_tick if fc_tick is not None else -1) != plant.deploy_tick:
        raise SilError(f"deploy tick mismatch: the simulator saw {plant.deploy_tick}, the "
                       f"flight computer reports {fc_tick}")
    rows = report["event_log"]
    log = np.array(rows, dtype=float).reshape(len(rows), len(EVENT_COLUMNS))
    # one replacement: the trigger's summary, by the outcome's own names, where the
    # sensor link left blanks (hil.simulator.computer_summary)
    peak = report["deploy_peak_mps2"]
    outcome = plant._replace(**summary_codes(report),
                             deploy_peak_mps2=peak if peak is not None else math.nan,
                             events_logged=len(rows))
    return replace(result_from_outcome(scenario, outcome, log),
                   fsw_core=report.get("core", "python"))


def merge_history(plant: np.ndarray, last_tick: int, readout: dict[str, list[float]]
                  ) -> dict[str, np.ndarray]:
    """The run's history: the simulator's rows with the trigger's columns taken from the
    flight computer's per-tick readout, matched by tick (NaN, mode 0, where the flight
    computer stepped no sample: a dropped frame)."""
    n = last_tick + 1
    hist = {name: plant[:n, j].copy() for j, name in enumerate(HISTORY_COLUMNS)}
    ticks = np.asarray(readout.get("tick", []), dtype=np.int64)
    inside = (ticks >= 0) & (ticks < n)
    for column in Readout._fields:  # the history's names: no mapping
        col = np.full(n, 0.0 if column == "mode" else np.nan)
        col[ticks[inside]] = np.asarray(readout.get(column, []), dtype=float)[inside]
        hist[column] = col
    return hist

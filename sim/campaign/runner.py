"""Run a campaign: chunks through the compiled kernel, locally or on Dask, resumable.

Run i's row depends only on (campaign, root seed, i): its inputs come from
:func:`sim.campaign.spec.run_inputs`, its flight from :func:`sim.loop.fly`
(compiled), its outcome fields from :func:`sim.closed_loop.result_from_outcome`
(the same function ``chute run`` reports through). Chunks are independent, so
chunk size, thread count and cluster placement cannot change a row.
"""

from __future__ import annotations

import math
import sys
import time
import typing
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from sim.campaign.kernel import OUTCOME_COLUMNS, run_block
from sim.campaign.results import CampaignIOError, ResultStore, code_version, rows_to_table
from sim.campaign.spec import CampaignSpec, run_inputs, run_scenario
from sim.closed_loop import RunResult, prepare, result_from_outcome
from sim.config import ConfigError
from sim.loop import HISTORY_COLUMNS, FlightOutcome

_OUTCOME_TYPES = typing.get_type_hints(FlightOutcome)


def _outcome_from_row(row: np.ndarray) -> FlightOutcome:
    return FlightOutcome(*(float(v) if _OUTCOME_TYPES[f] is float else int(v)
                           for f, v in zip(OUTCOME_COLUMNS, row, strict=True)))


def result_row(run: int, inputs: dict[str, Any], result: RunResult | None, error: str = ""
               ) -> dict[str, Any]:
    """One Parquet row: run index, seed stream, inputs, outcome, verdicts."""
    row: dict[str, Any] = {"run_index": run, "seed_stream_id": run}
    row.update(inputs)
    nan = math.nan
    r = result
    deployed = bool(r and r.deployed)
    verdicts = {v["name"]: bool(v["passed"]) for v in (r.verdicts if r else [])}
    heat = r.deploy_heating_ratio if r and r.deploy_heating_ratio else {}
    failure = ""
    if error:
        failure = "invalid_input"
    elif r is not None and not r.passed:
        failure = (f"no_deploy_{r.end_reason}" if not deployed else
                   "violates_" + next(k for k, ok in verdicts.items() if not ok))
    if r is not None and r.end_reason == "numerical_failure":
        failure = "numerical_failure"
    row.update({
        "deployed": deployed,
        "deploy_reason": r.deploy_reason if r else "none",
        "deploy_tick": r.deploy_tick if deployed else -1,
        "deploy_time_s": r.deploy_time_s if deployed else nan,
        "deploy_velocity_mps": r.deploy_velocity_mps if deployed else nan,
        "deploy_altitude_m": r.deploy_altitude_m if deployed else nan,
        "deploy_mach": r.deploy_mach if deployed else nan,
        "deploy_dynamic_pressure_pa": r.deploy_dynamic_pressure_pa if deployed else nan,
        "deploy_heating_ratio": nan,
        "deploy_heating_ratio_n3": heat.get("n3", nan),
        "deploy_heating_ratio_n3_5": heat.get("n3.5", nan),
        "peak_decel_mps2": r.peak_decel_mps2 if deployed else nan,
        "true_peak_decel_mps2": r.true_peak_decel_mps2 if r else nan,
        "true_peak_time_s": r.true_peak_time_s if r else nan,
        "fault_flags": ",".join(r.faults) if r else "",
        "invalid_samples": r.counters["invalid_samples"] if r else -1,
        "saturated_samples": r.counters["saturated_samples"] if r else -1,
        "spikes_rejected": r.counters["spikes_rejected"] if r else -1,
        "end_reason": r.end_reason if r else "invalid_input",
        "end_time_s": r.end_time_s if r else nan,
        "verdict_dynamic_pressure": verdicts.get("dynamic_pressure_pa", False),
        "verdict_mach": verdicts.get("mach", False),
        "verdict_heating": any(ok for k, ok in verdicts.items() if k.startswith("heating")),
        "verdict_altitude": verdicts.get("altitude_m", False),
        "success": bool(r is not None and not error and r.passed),
        "failure_reason": failure,
        "error": error,
    })
    if r is not None and deployed:
        name = next(k for k in verdicts if k.startswith("heating_ratio_n"))
        row["deploy_heating_ratio"] = heat.get(name[len("heating_ratio_"):], nan)
    return row


def compute_chunk(spec: CampaignSpec, start: int, stop: int, parallel: bool = True,
                  keep_history: int = 0) -> tuple[Any, Any]:
    """Rows (and kept histories) of runs [start, stop) as pyarrow Tables.

    Parameters
    ----------
    keep_history : int
        Histories are kept for runs with index < keep_history.
    """
    import pyarrow as pa

    inputs = [run_inputs(spec, i) for i in range(start, stop)]
    scenarios: list[Any] = []
    setups: list[Any] = []
    errors: dict[int, str] = {}
    for j, i in enumerate(range(start, stop)):
        try:
            s = run_scenario(spec, i, inputs[j])
            setups.append(prepare(s))
            scenarios.append(s)
        except (ConfigError, ValueError) as exc:
            errors[j] = str(exc)
            scenarios.append(None)
    keep = max(0, min(keep_history, stop) - start)
    rows_hist = max((su.setup.options.max_ticks + 1 for su in setups), default=0)
    # kept runs go first in the block so their history slots line up
    order = [j for j in range(stop - start) if j not in errors]
    kept = [j for j in order if j < keep]
    rest = [j for j in order if j >= keep]
    by_j = {j: setups[n] for n, j in enumerate(order)}
    block = [by_j[j] for j in kept + rest]
    outcomes, histories = run_block(block, parallel=parallel, keep_history=len(kept),
                                    history_rows=rows_hist)
    results: dict[int, RunResult] = {}
    for n, j in enumerate(kept + rest):
        results[j] = result_from_outcome(scenarios[j], _outcome_from_row(outcomes[n]))
    rows = [result_row(start + j, inputs[j], results.get(j), errors.get(j, ""))
            for j in range(stop - start)]
    hist_table = None
    if kept:
        parts = []
        for n, j in enumerate(kept):
            ticks = results[j].counters["ticks"]
            cols = {"run_index": np.full(ticks, start + j, np.int64),
                    "tick": np.arange(ticks, dtype=np.int64)}
            for c, name in enumerate(HISTORY_COLUMNS):
                cols[name] = histories[n, :ticks, c]
            parts.append(pa.table(cols))
        hist_table = pa.concat_tables(parts)
    return rows_to_table(rows), hist_table


def _remote_chunk(spec: CampaignSpec, start: int, stop: int, keep_history: int
                  ) -> tuple[Any, Any]:
    # one serial kernel per Dask worker thread (numba's workqueue is not reentrant)
    return compute_chunk(spec, start, stop, parallel=False, keep_history=keep_history)


class Progress:
    """Progress on stderr: a bar with rate and ETA on a terminal, plain lines otherwise."""

    def __init__(self, total: int, enabled: bool = True, interval_s: float = 10.0) -> None:
        self.total = total
        self.enabled = enabled
        self.tty = sys.stderr.isatty()
        self.t0 = time.monotonic()
        self.last = -math.inf
        self.interval = interval_s

    def update(self, done: int, final: bool = False) -> None:
        """Report ``done`` runs out of the total."""
        if not self.enabled:
            return
        now = time.monotonic()
        if not final and not self.tty and now - self.last < self.interval:
            return
        self.last = now
        el = max(now - self.t0, 1e-9)
        rate = done / el
        eta = (self.total - done) / rate if rate > 0 else math.inf
        eta_s = f"{eta:6.0f} s" if math.isfinite(eta) else "     ? s"
        if self.tty:
            width = 30
            fill = int(width * done / max(self.total, 1))
            sys.stderr.write(f"\r[{'#' * fill}{'.' * (width - fill)}] {done}/{self.total} "
                             f"{rate:7.1f} runs/s ETA {eta_s}")
            if final:
                sys.stderr.write("\n")
        else:
            sys.stderr.write(f"campaign: {done}/{self.total} runs, {rate:.1f} runs/s, "
                             f"ETA {eta_s.strip()}\n")
        sys.stderr.flush()


def warm_up(parallel: bool = True) -> float:
    """Compile the kernel, or load it from the on-disk cache (by flying one tiny
    block); returns the seconds it took."""
    from sim.scenario import load_scenario

    t0 = time.perf_counter()
    s = load_scenario("nominal")
    s = s.with_overrides(max_time_s=0.05)
    run_block([prepare(s)], parallel=parallel)
    return time.perf_counter() - t0


def kernel_cache_state(parallel: bool = True) -> str:
    """How this process got its kernel: ``"loaded"`` from the on-disk cache,
    ``"compiled"`` (and stored), or ``"off"`` (``CHUTE_NO_CACHE``)."""
    from sim.campaign.kernel import compiled_block
    from sim.jit import cache_stats, caching_enabled

    if not caching_enabled():
        return "off"
    hits, misses = cache_stats(compiled_block(parallel))
    return "loaded" if hits and not misses else "compiled"


def run_campaign(spec: CampaignSpec, out: Path, workers: int | None = None,
                 scheduler: str | None = None, resume: bool = False, keep_history: int = 0,
                 progress: bool = True,
                 on_chunk: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Run (or complete) a campaign into ``out``; returns the summary with timings.

    Raises
    ------
    CampaignIOError
        The output directory is refused or cannot be written.
    """
    from sim.campaign.results import summarise

    store = ResultStore(out)
    chash = spec.results_hash(keep_history)
    old = store.open(chash, resume)
    started = old.get("start_time") if old else datetime.now(UTC).isoformat()
    manifest = {
        "schema_version": 1, "campaign": spec.name, "campaign_path": spec.path,
        "description": spec.description, "scenario": spec.scenario_name, "runs": spec.runs,
        "root_seed": spec.seed, "chunk_size": spec.chunk_size, "config_hash": chash,
        "config": spec.document, "code_version": code_version(), "start_time": started,
        "end_time": None, "status": "running", "keep_history": keep_history,
        "seed_streams": "Philox4x32-10, key = root seed; counter = (tick, stream, run index)",
    }
    store.write_manifest(manifest)
    chunks = [(s, min(s + spec.chunk_size, spec.runs))
              for s in range(0, spec.runs, spec.chunk_size)]
    todo = [(a, b) for a, b in chunks if not store.chunk_done(a, b, chash)]
    bar = Progress(spec.runs, progress)
    done = spec.runs - sum(b - a for a, b in todo)
    bar.update(done)
    compile_s = 0.0
    kernel_s = 0.0
    cache_state = "none"  # nothing to compute

    def finish(a: int, b: int, table: Any, hist: Any) -> None:
        nonlocal done
        # histories first: the chunk's sidecar, written last, is the commit point
        if hist is not None:
            store.write_histories(a, hist)
        store.write_chunk(a, b, table, chash)
        done += b - a
        bar.update(done)
        if on_chunk:
            on_chunk(a, b)

    if todo and scheduler is None:
        import numba

        numba.set_num_threads(max(1, min(workers or numba.config.NUMBA_NUM_THREADS,
                                         numba.config.NUMBA_NUM_THREADS)))
        compile_s = warm_up(parallel=True)
        cache_state = kernel_cache_state(parallel=True)
        for a, b in todo:
            t0 = time.perf_counter()
            table, hist = compute_chunk(spec, a, b, parallel=True, keep_history=keep_history)
            kernel_s += time.perf_counter() - t0
            finish(a, b, table, hist)
    elif todo:
        from distributed import Client, as_completed

        try:
            client = Client(scheduler, timeout=30)
        except (OSError, TimeoutError) as exc:
            raise CampaignIOError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        try:
            t_c = time.perf_counter()
            client.run(warm_up, False)  # compile on every worker before timing
            compile_s = time.perf_counter() - t_c
            states = set(client.run(kernel_cache_state, False).values())
            cache_state = states.pop() if len(states) == 1 else "mixed"
            t0 = time.perf_counter()
            futures = {client.submit(_remote_chunk, spec, a, b, keep_history, pure=False): (a, b)
                       for a, b in todo}
            for fut in as_completed(futures):
                a, b = futures[fut]
                table, hist = fut.result()
                finish(a, b, table, hist)
            kernel_s = time.perf_counter() - t0
        finally:
            client.close()
    bar.update(done, final=True)
    for a, b in chunks:
        if not store.chunk_done(a, b, chash):
            raise CampaignIOError(f"chunk {a}..{b - 1} failed its checksum after writing")
    digest = store.combine(a for a, _ in chunks)
    import pyarrow.parquet as pq

    summary = summarise(pq.read_table(store.results_path))
    computed = sum(b - a for a, b in todo)
    summary.update({
        "campaign": spec.name, "root_seed": spec.seed, "config_hash": chash,
        "runs_computed": computed,
        "runs_per_second": computed / kernel_s if kernel_s > 0 else None,
        "compile_seconds": compile_s, "compile_cache": cache_state, "kernel_seconds": kernel_s,
        "results": str(store.results_path), "manifest": str(store.manifest_path),
        "summary_path": str(store.summary_path),
        "histories": str(store.histories_path) if store.histories_path.exists() else None,
    })
    from sim.campaign.results import write_json_atomic

    write_json_atomic(store.summary_path, summary)
    manifest.update({"end_time": datetime.now(UTC).isoformat(), "status": "complete",
                     "results_sha256": digest, "chunks": len(chunks)})
    store.write_manifest(manifest)
    return summary


def run_only(spec: CampaignSpec, run: int) -> dict[str, Any]:
    """Run ``run`` alone through the compiled kernel; its row."""
    if not 0 <= run < spec.runs:
        raise ConfigError(f"--only {run}: the campaign has runs 0..{spec.runs - 1}")
    table, _ = compute_chunk(spec, run, run + 1, parallel=False)
    return table.to_pylist()[0]


__all__ = ["CampaignIOError", "compute_chunk", "result_row", "run_campaign", "run_only"]

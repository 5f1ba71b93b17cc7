"""Run a campaign: chunks through the compiled kernel, locally or on Dask, resumable.

Run i's row depends only on (campaign, root seed, i): its inputs come from
:func:`sim.campaign.spec.run_inputs`, its flight from :func:`sim.closedloop.flight.fly`
(compiled), its outcome fields from :func:`sim.closedloop.flight.result_from_outcome`
(the same function ``chute run`` reports through). Chunks are independent, so
chunk size, thread count and cluster placement cannot change a row.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from sim.campaign.kernel import OUTCOME_COLUMNS, run_block
from sim.campaign.results import SCHEMA_VERSION, CampaignIOError, ResultStore, code_version
from sim.campaign.spec import CampaignSpec, run_inputs, run_scenario
from sim.closedloop.flight import (
    OUTCOME_EXTRAS,
    RunResult,
    flight_setup,
    outcome_columns,
    prepare_flight,
)
from sim.closedloop.loop import HISTORY_COLUMNS
from sim.closedloop.scenario import QUALIFICATION_TABLE, Scenario
from sim.config import ConfigError
from sim.fsw_config import fsw_hash
from sim.jit import cache_notes, cache_problem


def result_columns(runs: np.ndarray, inputs: dict[str, list[Any]], outcomes: np.ndarray,
                   rates_hz: np.ndarray, qualifications: list[Any],
                   errors: list[str]) -> dict[str, Any]:
    """The result columns of a set of runs, computed column by column (no row dicts).

    Parameters
    ----------
    runs : numpy.ndarray
        Run indices.
    inputs : dict of lists
        Each input column (:func:`sim.campaign.spec.run_inputs`), one value per run.
    outcomes : numpy.ndarray, shape (n, len(OUTCOME_COLUMNS))
        Kernel outcomes (rows of runs with an error are ignored).
    rates_hz : numpy.ndarray
        Each run's sample rate (ticks to seconds).
    qualifications : list
        Each run's :class:`sim.closedloop.scenario.Qualification` (None where the run has an error).
    errors : list of str
        "" or the message of a run whose inputs the models refused.

    Returns
    -------
    dict
        Column name -> numpy array or list, in the results' schema order.
    """
    err = np.array([bool(e) for e in errors], dtype=bool)
    ok = ~err
    cols = outcome_columns(outcomes, rates_hz, qualifications, ok)
    deployed = cols["deployed"]
    n_exp = cols["heating_exponent"]
    end_names = np.array(cols["end_reason"], dtype=object)
    failure = np.full(runs.size, "", dtype=object)
    # the first failing limit wins
    for lim in reversed(QUALIFICATION_TABLE):
        violated = np.array([lim.failure_reason(x) for x in n_exp], dtype=object)
        failure = np.where(deployed & ~cols[lim.verdict_column], violated, failure)
    failure = np.where(ok & ~deployed, "no_deploy_" + end_names.astype(str), failure)
    failure = np.where(ok & (end_names == "numerical_failure"), "numerical_failure", failure)
    failure = np.where(err, "invalid_input", failure)
    out: dict[str, Any] = {"run_index": runs.astype(np.int64),
                           "seed_stream_id": runs.astype(np.int64)}
    out.update(inputs)
    out.update({k: v for k, v in cols.items() if k not in OUTCOME_EXTRAS})
    out["end_reason"] = np.where(err, "invalid_input", end_names).astype(str).tolist()
    out.update({"success": ok & cols["passed"], "failure_reason": failure.astype(str).tolist(),
                "error": list(errors)})
    return out


def result_row(run: int, inputs: dict[str, Any], result: RunResult | None,
               scenario: Scenario | None = None, error: str = "") -> dict[str, Any]:
    """One run's row from a ``chute run`` result of ``scenario`` (or its error):
    :func:`result_columns` for a single run."""
    outcome = np.full((1, len(OUTCOME_COLUMNS)), np.nan)
    rate = 1.0
    qual = None
    if result is not None:
        if scenario is None or result.outcome is None:
            raise ValueError("result_row needs a result flown by chute run (its outcome) "
                             "and its scenario")
        # the row from the outcome the result was built from: one path, no reverse
        outcome[0] = np.array(result.outcome, dtype=float)
        rate = scenario.fsw.sample_rate_hz
        qual = scenario.qualification
    cols = result_columns(np.array([run]), {k: [v] for k, v in inputs.items()}, outcome,
                          np.array([rate]), [qual], [error])
    return {k: (v[0].item() if isinstance(v, np.ndarray) else v[0]) for k, v in cols.items()}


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
            setups.append(prepare_flight(s))
            scenarios.append(s)
        except (ConfigError, ValueError) as exc:
            errors[j] = str(exc)
            scenarios.append(None)
    keep = max(0, min(keep_history, stop) - start)
    rows_hist = max((flight_setup(su.setup).options.max_ticks + 1 for su in setups),
                    default=0)
    # kept runs go first in the block so their history slots line up
    order = [j for j in range(stop - start) if j not in errors]
    kept = [j for j in order if j < keep]
    rest = [j for j in order if j >= keep]
    by_j = {j: setups[n] for n, j in enumerate(order)}
    block = [by_j[j] for j in kept + rest]
    outcomes, histories = run_block(block, parallel=parallel, keep_history=len(kept),
                                    history_rows=rows_hist, fsw_core=spec.fsw_core)
    n = stop - start
    by_run = np.full((n, len(OUTCOME_COLUMNS)), np.nan)
    for row, j in enumerate(kept + rest):
        by_run[j] = outcomes[row]
    rates = np.array([s.fsw.sample_rate_hz if s is not None else 1.0 for s in scenarios])
    columns = {k: [inp[k] for inp in inputs] for k in inputs[0]} if inputs else {}
    cols = result_columns(np.arange(start, stop), columns, by_run, rates,
                          [s.qualification if s is not None else None for s in scenarios],
                          [errors.get(j, "") for j in range(n)])
    hist_table = None
    if kept:
        parts = []
        for row, j in enumerate(kept):
            ticks = int(by_run[j, _LAST_TICK]) + 1
            hcols = {"run_index": np.full(ticks, start + j, np.int64),
                     "tick": np.arange(ticks, dtype=np.int64)}
            for c, name in enumerate(HISTORY_COLUMNS):
                hcols[name] = histories[row, :ticks, c]
            parts.append(pa.table(hcols))
        hist_table = pa.concat_tables(parts)
    return pa.table(cols), hist_table


_LAST_TICK = OUTCOME_COLUMNS.index("last_tick")


def _remote_chunk(spec: CampaignSpec, start: int, stop: int, keep_history: int
                  ) -> tuple[Any, Any]:
    # one serial kernel per Dask worker thread (numba's workqueue is not reentrant)
    return compute_chunk(spec, start, stop, parallel=False, keep_history=keep_history)


#: What :func:`warm_up` flies for each model: the nominal scenario (over the note's Mars,
#: at rest; rotating along the equator), for a twentieth of a second.
WARM_UP_SETTINGS = {"planar": (), "rotating": ("entry.model=rotating", "entry.latitude_deg=0",
                                               "entry.heading_deg=90")}


def warm_up(parallel: bool = True, model: str = "planar", fsw_core: str = "python") -> float:
    """Compile the kernel of ``model`` (``[entry] model``) and the trigger core, or load
    it from the on-disk cache (by flying one tiny block); returns the seconds it took."""
    from sim.closedloop.scenario import load_scenario, parse_settings

    t0 = time.perf_counter()
    s = load_scenario("nominal", overrides=parse_settings(list(WARM_UP_SETTINGS[model])))
    s = s.with_overrides(max_time_s=0.05)
    run_block([prepare_flight(s)], parallel=parallel, fsw_core=fsw_core)
    return time.perf_counter() - t0


def kernel_cache_state(parallel: bool = True, model: str = "planar",
                       fsw_core: str = "python") -> str:
    """How this process got its kernel (of ``model``): ``"loaded"`` from the on-disk
    cache, ``"compiled"`` (and stored), ``"off"`` (``CHUTE_NO_CACHE``) or
    ``"unavailable"`` (the cache directory cannot be used; see
    :func:`sim.jit.cache_problem`)."""
    from sim.campaign.kernel import compiled_block
    from sim.jit import cache_stats, caching_enabled

    if not caching_enabled():
        return "off"
    if cache_problem():
        return "unavailable"
    hits, misses = cache_stats(compiled_block(parallel, model, fsw_core))
    return "loaded" if hits and not misses else "compiled"


def run_campaign(spec: CampaignSpec, out: Path, workers: int | None = None,
                 scheduler: str | None = None, resume: bool = False, keep_history: int = 0,
                 on_progress: Callable[[int, int, bool], None] | None = None,
                 on_chunk: Callable[[int, int], None] | None = None,
                 warnings: list[str] | None = None) -> dict[str, Any]:
    """Run (or complete) a campaign into ``out``; returns the summary with timings.

    ``on_progress(done, total, final)`` is called with the runs done before the
    first chunk, after each chunk and once at the end (``final`` True); the CLI
    passes :class:`chute.contract.Progress`. ``on_chunk(start, stop)`` is called
    after each chunk is committed. ``warnings`` (the preflight check's) are recorded in
    the manifest beside the baseline's overrides.

    Raises
    ------
    CampaignIOError
        The output directory is refused or cannot be written.
    """
    from sim.campaign.results import summarise

    store = ResultStore(out)
    chash = spec.results_hash(keep_history)
    inputs = [{"path": p, "sha256": d} for p, d in spec.inputs]
    old = store.open(chash, resume, inputs, spec.code)
    started = old.get("start_time") if old else datetime.now(UTC).isoformat()
    manifest = {
        "schema_version": SCHEMA_VERSION, "campaign": spec.name, "campaign_path": spec.path,
        "description": spec.description, "scenario": spec.scenario_name, "runs": spec.runs,
        "root_seed": spec.seed, "chunk_size": spec.chunk_size, "config_hash": chash,
        "config": spec.document, "code_version": code_version(), "start_time": started,
        "end_time": None, "status": "running", "keep_history": keep_history,
        "seed_streams": "Philox4x32-10, key = root seed; counter = (tick, stream, run index)",
        "fsw": spec.baseline.fsw_name, "fsw_hash": fsw_hash(spec.baseline.fsw_values),
        "overrides": list(spec.baseline.overrides), "warnings": list(warnings or []),
        "model": spec.baseline.entry.model, "fsw_core": spec.fsw_core,
        "sweep_columns": [a.column for a in spec.sweep],
        "input_files": inputs, "code_sha256": spec.code,
    }
    try:
        store.write_manifest(manifest)
    except CampaignIOError as exc:
        # before any run: the directory cannot take the campaign (usage, exit 2)
        text = str(exc)
        raise CampaignIOError(text if text.startswith("--out") else f"--out {out}: {text}"
                              ) from None
    chunks = [(s, min(s + spec.chunk_size, spec.runs))
              for s in range(0, spec.runs, spec.chunk_size)]
    todo = [(a, b) for a, b in chunks if not store.chunk_done(a, b, chash)]
    done = spec.runs - sum(b - a for a, b in todo)

    def report(final: bool = False) -> None:
        if on_progress is not None:
            on_progress(done, spec.runs, final)

    report()
    compile_s = 0.0
    kernel_s = 0.0
    cache_state = "none"  # nothing to compute
    model = spec.baseline.entry.model  # a campaign flies its baseline's model

    def finish(a: int, b: int, table: Any, hist: Any) -> None:
        nonlocal done
        # histories first: the chunk's sidecar, written last, is the commit point
        if hist is not None:
            store.write_histories(a, hist)
        store.write_chunk(a, b, table, chash)
        done += b - a
        report()
        if on_chunk:
            on_chunk(a, b)

    if todo and scheduler is None:
        import numba

        numba.set_num_threads(max(1, min(workers or numba.config.NUMBA_NUM_THREADS,
                                         numba.config.NUMBA_NUM_THREADS)))
        compile_s = warm_up(parallel=True, model=model, fsw_core=spec.fsw_core)
        cache_state = kernel_cache_state(parallel=True, model=model, fsw_core=spec.fsw_core)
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
            # compile on every worker before timing
            client.run(warm_up, False, model, spec.fsw_core)
            compile_s = time.perf_counter() - t_c
            states = set(client.run(kernel_cache_state, False, model, spec.fsw_core).values())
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
    report(final=True)
    for a, b in chunks:
        if not store.chunk_done(a, b, chash):
            raise CampaignIOError(f"chunk {a}..{b - 1} failed its checksum after writing")
    digest = store.combine(a for a, _ in chunks)
    import pyarrow.parquet as pq

    summary = summarise(pq.read_table(store.results_path), [a.column for a in spec.sweep])
    computed = sum(b - a for a, b in todo)
    summary.update({
        "campaign": spec.name, "root_seed": spec.seed, "config_hash": chash,
        "fsw": spec.baseline.fsw_name, "fsw_hash": fsw_hash(spec.baseline.fsw_values),
        "runs_computed": computed,
        "runs_per_second": computed / kernel_s if kernel_s > 0 else None,
        "model": model, "fsw_core": spec.fsw_core, "compile_seconds": compile_s,
        "compile_cache": cache_state,
        "compile_cache_notes": [*([cache_problem()] if cache_problem() else []),
                                *cache_notes()],
        "kernel_seconds": kernel_s,
        "results": str(store.results_path), "manifest": str(store.manifest_path),
        "summary_path": str(store.summary_path),
        "histories": str(store.histories_path) if store.histories_path.exists() else None,
    })
    from sim.campaign.results import write_json

    write_json(store.summary_path, summary)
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

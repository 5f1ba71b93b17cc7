"""The campaign kernel: :func:`sim.loop.fly`, compiled, over a block of runs.

:func:`fly_block` is plain Python over the same :func:`sim.loop.fly` that
``chute run`` flies; :func:`compiled_block` compiles it with numba, with
``parallel=True`` (runs spread over all threads with ``numba.prange``) or
serial (one block per Dask worker thread: numba's default threading layer
must not be entered from two threads at once). Each run writes only its own
rows, so the result does not depend on the number of threads.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import prange

from sim.jit import compile_function
from sim.loop import EVENT_COLUMNS, HISTORY_COLUMNS, FlightOutcome, fly

#: Columns of the outcome array (the :class:`sim.loop.FlightOutcome` fields).
OUTCOME_COLUMNS = FlightOutcome._fields


def _store(row: np.ndarray, out: FlightOutcome) -> None:
    # ints are exact in float64 below 2^53 (ticks, counters, the fault mask)
    row[0] = out.deploy_tick
    row[1] = out.deploy_velocity_mps
    row[2] = out.deploy_altitude_m
    row[3] = out.deploy_mach
    row[4] = out.deploy_dynamic_pressure_pa
    row[5] = out.deploy_heating_ratio_n3
    row[6] = out.deploy_heating_ratio_n3_5
    row[7] = out.deploy_reason
    row[8] = out.deploy_peak_mps2
    row[9] = out.true_peak_decel_mps2
    row[10] = out.true_peak_tick
    row[11] = out.end_reason
    row[12] = out.last_tick
    row[13] = out.final_mode
    row[14] = out.faults
    row[15] = out.invalid_samples
    row[16] = out.saturated_samples
    row[17] = out.spikes_rejected
    row[18] = out.frames_rejected
    row[19] = out.events_logged


def fly_block(setups: Any, outcomes: np.ndarray, histories: np.ndarray) -> None:
    """Fly every setup of a block; outcome i goes to ``outcomes[i]``.

    Parameters
    ----------
    setups : sequence of FlightSetup
        A ``numba.typed.List`` when compiled.
    outcomes : numpy.ndarray, shape (n, len(OUTCOME_COLUMNS))
        Filled in place (see :func:`_store` for the column order).
    histories : numpy.ndarray, shape (n_keep, rows, len(HISTORY_COLUMNS))
        Per-tick histories of the block's first ``n_keep`` runs.
    """
    n = len(setups)
    n_keep = histories.shape[0]
    for j in prange(n):
        i = np.int64(j)  # prange counts in uint64; typed-list indexing wants int64
        if i < n_keep:
            hist = histories[i]
        else:
            hist = np.zeros((0, histories.shape[2]))
        log = np.zeros((0, len(EVENT_COLUMNS)))
        out = fly(setups[i], hist, log)
        _store(outcomes[i], out)


def compiled_block(parallel: bool = True) -> Any:
    """:func:`fly_block` compiled (once per process and mode)."""
    return compile_function(fly_block, parallel=parallel)


def run_block(setups: list[Any], parallel: bool = True, keep_history: int = 0,
              history_rows: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Fly a block of setups with the compiled kernel.

    Returns
    -------
    (outcomes, histories)
        ``outcomes`` has one row per setup; ``histories`` one (rows, 9) array
        per kept run.
    """
    from numba.typed import List

    typed = List()
    for s in setups:
        typed.append(s)
    outcomes = np.full((len(setups), len(OUTCOME_COLUMNS)), np.nan)
    keep = min(keep_history, len(setups))
    histories = np.zeros((keep, history_rows if keep else 0, len(HISTORY_COLUMNS)))
    if setups:
        compiled_block(parallel)(typed, outcomes, histories)
    return outcomes, histories

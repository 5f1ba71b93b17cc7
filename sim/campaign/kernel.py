"""The campaign kernel: :func:`sim.closedloop.flight.fly`, compiled, over a block of runs.

A block is structure-of-arrays (:class:`Block`): one float64 and one int64
row per run (its :class:`sim.closedloop.loop.FlightSetup`, laid out by
:class:`sim.rows.RowLayout`), and the block's packed tables, fault rows and
commands with each run's span into them. :func:`fly_block` is plain Python
over the same :func:`sim.closedloop.flight.fly` that ``chute run`` flies; it builds each
run's setup from its rows inside the compiled loop. :func:`compiled_block`
compiles it with numba, with ``parallel=True`` (runs spread over all threads
with ``numba.prange``) or serial (one block per Dask worker thread: numba's
default threading layer must not be entered from two threads at once). Each
run writes only its own rows, so the result does not depend on the number of
threads.

The skeleton is written once and specialised per model (:data:`KERNELS`): the
planar kernel is :func:`fly_block` itself; the rotating-planet one
(``[entry] model = "rotating"``) is the same code with its per-run flight bound to
:func:`sim.closedloop.flight.fly_globe` and its rows laid out as a
:class:`sim.closedloop.globe.GlobeSetup` (:func:`sim.jit.rebound`). :func:`run_block`
sends each flight to its model's kernel.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numba import prange

from sim.closedloop.eventlog import EVENT_COLUMNS
from sim.closedloop.flight import fly, fly_globe
from sim.closedloop.flight_c import fly_c, fly_globe_c
from sim.closedloop.globe import GlobeSetup
from sim.closedloop.loop import HISTORY_COLUMNS, FlightOutcome, FlightSetup
from sim.closedloop.onboard_c import load_c_library
from sim.jit import compile_function, rebound
from sim.rows import RowLayout, row_writer
from sim.sensors.imu import FAULT_COLUMNS

#: Columns of the outcome array (the :class:`sim.closedloop.loop.FlightOutcome` fields).
OUTCOME_COLUMNS = FlightOutcome._fields
#: The row layout of a run's setup.
SETUP_LAYOUT = RowLayout(FlightSetup)
#: Columns of a block's span array: each run's [start, stop) in the packed arrays.
SPAN_COLUMNS = ("tables_start", "tables_stop", "faults_start", "faults_stop",
                "commands_start", "commands_stop")

unpack_setup = SETUP_LAYOUT.unpacker()
store_outcome = row_writer(FlightOutcome)


class Block(NamedTuple):
    """A block of runs as structure-of-arrays (what :func:`fly_block` reads).

    Attributes
    ----------
    reals, ints : numpy.ndarray
        Setup rows, shapes (n, SETUP_LAYOUT.n_real) float64 and (n, SETUP_LAYOUT.n_int) int64.
    spans : numpy.ndarray
        (n, len(SPAN_COLUMNS)) int64.
    tables : numpy.ndarray
        Every distinct plant table of the block, concatenated (float64).
    faults : numpy.ndarray
        (total, len(FAULT_COLUMNS)) float64.
    commands : numpy.ndarray
        (total, 2) int64.
    """

    reals: np.ndarray
    ints: np.ndarray
    spans: np.ndarray
    tables: np.ndarray
    faults: np.ndarray
    commands: np.ndarray


def pack_block(flights: Sequence[Any]) -> Block:
    """Lay out prepared flights (:class:`sim.closedloop.loop.PreparedFlight`) as a :class:`Block`.

    Runs whose tables are equal share one copy (a campaign over four
    atmospheres packs four tables, whatever its size). The flights are all of one
    model (:func:`kernel_for`), whose layout the setup rows follow.
    """
    n = len(flights)
    kinds = {kernel_for(f.setup).name for f in flights}
    if len(kinds) > 1:
        raise ValueError(f"a block flies one model; these flights are {sorted(kinds)}")
    layout = kernel_for(flights[0].setup).layout if flights else SETUP_LAYOUT
    reals, ints = layout.pack_many([f.setup for f in flights])
    spans = np.zeros((n, len(SPAN_COLUMNS)), dtype=np.int64)
    table_parts: list[np.ndarray] = []
    seen: dict[bytes, tuple[int, int]] = {}
    n_tables = n_faults = n_commands = 0
    for i, f in enumerate(flights):
        key = f.tables.tobytes()
        if key not in seen:
            seen[key] = (n_tables, n_tables + f.tables.size)
            table_parts.append(f.tables)
            n_tables += f.tables.size
        a, b = seen[key]
        nf = f.imu_faults.shape[0]
        nc = f.commands.shape[0]
        spans[i] = (a, b, n_faults, n_faults + nf, n_commands, n_commands + nc)
        n_faults += nf
        n_commands += nc
    tables = np.ascontiguousarray(np.concatenate(table_parts) if table_parts else np.zeros(0))
    faults = np.zeros((0, len(FAULT_COLUMNS)))
    commands = np.zeros((0, 2), dtype=np.int64)
    if n_faults:
        faults = np.ascontiguousarray(np.concatenate([f.imu_faults for f in flights]))
    if n_commands:
        commands = np.ascontiguousarray(np.concatenate([f.commands for f in flights]))
    return Block(reals, ints, spans, tables, faults, commands.astype(np.int64))


def fly_block(reals: np.ndarray, ints: np.ndarray, spans: np.ndarray, tables: np.ndarray,
              faults: np.ndarray, commands: np.ndarray, outcomes: np.ndarray,
              histories: np.ndarray) -> None:
    """Fly every run of a block; outcome i goes to ``outcomes[i]``.

    Parameters
    ----------
    reals, ints, spans, tables, faults, commands : numpy.ndarray
        The fields of a :class:`Block`.
    outcomes : numpy.ndarray, shape (n, len(OUTCOME_COLUMNS))
        Filled in place, column j = field j of :class:`sim.closedloop.loop.FlightOutcome`.
    histories : numpy.ndarray, shape (n_keep, rows, len(HISTORY_COLUMNS))
        Per-tick histories of the block's first ``n_keep`` runs.
    """
    n = reals.shape[0]
    n_keep = histories.shape[0]
    empty = np.zeros((0, histories.shape[2]))
    for j in prange(n):
        i = np.int64(j)
        fly_run(reals[i], ints[i], spans[i], tables, faults, commands, outcomes[i],
                histories[i] if i < n_keep else empty)


def fly_run(reals: np.ndarray, ints: np.ndarray, span: np.ndarray, tables: np.ndarray,
            faults: np.ndarray, commands: np.ndarray, outcome: np.ndarray,
            history: np.ndarray) -> None:
    """Fly one run of a block (its setup rows and span) into its outcome row and history."""
    setup = unpack_setup(reals, ints)
    # private copies, allocated here and not in the prange body (where numba may hoist
    # an allocation out of the loop and share it). They date from when the loop
    # reference-counted its arrays every tick (a count shared by two threads ping-pongs
    # one cache line between the cores); fly now reads them through sim.jit.borrowed
    # views, and a copy per run still keeps each thread's data on its own lines
    log = np.zeros((0, len(EVENT_COLUMNS)))
    out = fly(setup, tables[span[0]:span[1]].copy(), faults[span[2]:span[3]].copy(),
              commands[span[4]:span[5]].copy(), history.copy() if history.shape[0] == 0
              else history, log)
    store_outcome(outcome, out)


class BlockKernel(NamedTuple):
    """The kernel for one model: :func:`fly_block` specialised to fly its setups.

    Attributes
    ----------
    name : str
        The model (``[entry] model``).
    setup_class : type
        The setup its rows hold.
    layout : RowLayout
        Their layout.
    block : function
        :func:`fly_block` itself (planar) or specialised (:func:`sim.jit.rebound`).
    """

    name: str
    setup_class: type
    layout: RowLayout
    block: Any


def _specialised(name: str, setup_class: type, flight: Any) -> BlockKernel:
    """:func:`fly_block` and its :func:`fly_run` with ``flight`` flying each run's setup of
    ``setup_class`` (the skeleton's code shared, not copied)."""
    layout = RowLayout(setup_class)
    per_run = rebound(fly_run, f"fly_run_{name}", {"fly": flight,
                                                    "unpack_setup": layout.unpacker()})
    return BlockKernel(name, setup_class, layout,
                       rebound(fly_block, f"fly_block_{name}", {"fly_run": per_run}))


#: The kernels by model: the planar one is the skeleton itself (what ``chute compile``
#: stores), the rotating one flies :func:`sim.closedloop.flight.fly_globe`; each again
#: with the trigger in C (``_c``: :mod:`sim.closedloop.flight_c`).
KERNELS = (BlockKernel("planar", FlightSetup, SETUP_LAYOUT, fly_block),
           _specialised("rotating", GlobeSetup, fly_globe),
           _specialised("planar_c", FlightSetup, fly_c),
           _specialised("rotating_c", GlobeSetup, fly_globe_c))
#: The suffix of a kernel's name for each trigger core.
CORE_SUFFIX = {"python": "", "c": "_c"}


def kernel_for(setup: Any, fsw_core: str = "python") -> BlockKernel:
    """The kernel that flies a prepared flight's setup with the trigger core ``fsw_core``."""
    suffix = CORE_SUFFIX[fsw_core]
    for k in KERNELS:
        if isinstance(setup, k.setup_class) and k.name.endswith(suffix) and (
                suffix or not k.name.endswith("_c")):
            return k
    raise TypeError(f"no campaign kernel flies a {type(setup).__name__}")


def compiled_block(parallel: bool = True, model: str = "planar",
                   fsw_core: str = "python") -> Any:
    """:func:`fly_block` for ``model`` and the trigger core compiled (once per process and
    mode)."""
    name = model + CORE_SUFFIX[fsw_core]
    kernel = next((k for k in KERNELS if k.name == name), None)
    if kernel is None:
        raise ValueError(f"no campaign kernel for model {model!r}: one of "
                         f"{[k.name for k in KERNELS]}")
    if fsw_core == "c":
        load_c_library()  # its symbols known to numba's linker before compile or load
    return compile_function(kernel.block, parallel=parallel)


def run_block(flights: Sequence[Any], parallel: bool = True, keep_history: int = 0,
              history_rows: int = 0, fsw_core: str = "python") -> tuple[np.ndarray, np.ndarray]:
    """Fly a block of prepared flights with the compiled kernel.

    Flights of each model go through that model's kernel with the trigger core
    ``fsw_core`` (:data:`KERNELS`), in their order; the rows come back in the flights'
    order.

    Returns
    -------
    (outcomes, histories)
        ``outcomes`` has one row per flight; ``histories`` one (rows, columns) array
        per kept run (the first ``keep_history`` flights).
    """
    outcomes = np.full((len(flights), len(OUTCOME_COLUMNS)), np.nan)
    keep = min(keep_history, len(flights))
    histories = np.zeros((keep, history_rows if keep else 0, len(HISTORY_COLUMNS)))
    for kernel in KERNELS:
        which = [i for i, f in enumerate(flights) if kernel_for(f.setup, fsw_core) is kernel]
        if not which:
            continue
        kept = [i for i in which if i < keep]
        part = np.full((len(which), len(OUTCOME_COLUMNS)), np.nan)
        part_hist = np.zeros((len(kept), histories.shape[1], len(HISTORY_COLUMNS)))
        block = compiled_block(parallel, kernel.name.removesuffix("_c"), fsw_core)
        block(*pack_block([flights[i] for i in which]), part, part_hist)
        outcomes[which] = part
        for row, i in enumerate(kept):  # kept flights come first, so first in their part
            histories[i] = part_hist[row]
    return outcomes, histories

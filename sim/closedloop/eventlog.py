"""The event log's row: one layout for every computer that hosts the trigger.

A row is the event's tick and its id mask, then the trigger's telemetry frame with
its tick replaced by the event's own (:data:`EVENT_COLUMNS`, generated from
:class:`flightsw.trigger.Telemetry` by :mod:`sim.rows`). The closed loop writes it
into its numpy log (compiled), the SIL flight computer into a list it reports: the
same function, so the two logs cannot differ in layout. Importing this module imports
no numpy (the flight computer's process starts without it).
"""

from __future__ import annotations

from typing import Any

from flightsw.trigger import Telemetry
from sim.rows import row_columns, row_writer

#: Columns of the event log: the event's tick and id mask, then the telemetry frame.
EVENT_COLUMNS = ("tick", "mask", *row_columns(Telemetry))
store_telemetry = row_writer(Telemetry, offset=2)


def write_event_row(row: Any, tick: int, mask: int, tel: Telemetry) -> None:
    """Fill ``row`` (a float64 row or a list of :data:`EVENT_COLUMNS`' length) with one
    event: its tick and mask, then ``tel`` with its tick replaced by the event's own (the
    frame is the last step's)."""
    row[0] = tick
    row[1] = mask
    store_telemetry(row, tel)
    row[2] = tick

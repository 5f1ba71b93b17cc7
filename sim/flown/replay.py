"""The trigger fed an acceleration series at its own rate: a measured record or a flown one.

:func:`replay` runs :func:`flightsw.trigger.step` once per tick of the parameter
set's rate, tick k at ``start_s + k / rate``, armed before the first tick. Every
channel reads the same value, valid and not saturated (a record is one axis).

A record sampled at another rate is read as a flight computer polling the sensor
reads it (:func:`held_record`, :func:`sim.sensors.record.held_sample`): at each
tick, the newest sample taken at or before it (a zero-order hold). A NaN reading
(outside the record) is fed as an invalid sample.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from flightsw.parameters import Params
from flightsw.trigger import (
    Command,
    CommandId,
    DeployReason,
    Inputs,
    Mode,
    handle_command,
    initial_state,
    step,
    telemetry,
)
from sim.sensors.record import held_sample, record_end_s


class TriggerRun(NamedTuple):
    """What the trigger did over a series.

    Attributes
    ----------
    time_s : numpy.ndarray
        Each tick's time, s (the series' clock).
    reading_mps2, filtered_mps2, peak_mps2, threshold_mps2 : numpy.ndarray
        The reading fed, the filtered value, the held peak and the deploy threshold.
    mode : numpy.ndarray
        The mode after each tick (:class:`flightsw.trigger.Mode` values).
    deploy_time_s : float or None
        The tick the deploy was commanded, s (None: not by the end).
    deploy_reason : str
        ``"ratio"``, ``"backup_timer"``, ``"arm_timeout"``, ``"forced"`` or ``"none"``.
    entry_time_s, peak_passed_time_s : float or None
        When the trigger detected entry and declared the peak passed.
    held_peak_mps2 : float
        The peak it held at the end, m/s^2.
    """

    time_s: np.ndarray
    reading_mps2: np.ndarray
    filtered_mps2: np.ndarray
    peak_mps2: np.ndarray
    threshold_mps2: np.ndarray
    mode: np.ndarray
    deploy_time_s: float | None
    deploy_reason: str
    entry_time_s: float | None
    peak_passed_time_s: float | None
    held_peak_mps2: float


def held_record(time_s: np.ndarray, values: np.ndarray) -> Callable[[float], float]:
    """t -> the record read at t (:func:`sim.sensors.record.held_sample`)."""
    end_s = record_end_s(time_s)

    def reading(t: float) -> float:
        return held_sample(time_s, values, t, end_s)
    return reading


def replay(params: Params, reading: Callable[[float], float], start_s: float, end_s: float,
           after_deploy_s: float = 2.0) -> TriggerRun:
    """Run the trigger over ``reading`` from ``start_s`` to ``end_s`` (or a little past
    its deploy, for the plots).

    Parameters
    ----------
    params : Params
        The parameter set (its rate sets the ticks).
    reading : callable
        t (s) -> axial acceleration, m/s^2.
    start_s, end_s : float
        The first tick's time and the last time to run, s.
    after_deploy_s : float
        How long to keep running after a deploy, s.
    """
    rate = params.sample_rate_hz
    n = int((end_s - start_s) * rate) + 1
    state = initial_state(params)
    state, _ = handle_command(state, Command(0, CommandId.ARM), params)
    cols: dict[str, list[float]] = {k: [] for k in ("t", "x", "f", "p", "th", "m")}
    deploy_tick = entry_tick = peak_tick = -1
    stop = n
    for k in range(n):
        t = start_s + k / rate
        x = reading(t)
        ok = not math.isnan(x)
        state, out = step(state, Inputs(k, (x, x, x), (ok, ok, ok),
                                        (False, False, False)), params)
        tel = telemetry(state, params)
        for key, v in zip(cols, (t, x, tel.filtered_mps2, tel.peak_mps2, tel.threshold_mps2,
                                 tel.mode), strict=True):
            cols[key].append(v)
        if entry_tick < 0 and state.mode >= Mode.ENTRY_DETECTED:
            entry_tick = k
        if peak_tick < 0 and state.mode >= Mode.PEAK_PASSED:
            peak_tick = k
        if deploy_tick < 0 and out.deploy:
            deploy_tick = k
            stop = min(n, k + int(after_deploy_s * rate) + 1)
        if k + 1 >= stop:
            break

    def at(tick: int) -> float | None:
        return None if tick < 0 else start_s + tick / rate

    reason = DeployReason(state.deploy_reason).name.lower() if deploy_tick >= 0 else "none"
    return TriggerRun(time_s=np.array(cols["t"]), reading_mps2=np.array(cols["x"]),
                      filtered_mps2=np.array(cols["f"]), peak_mps2=np.array(cols["p"]),
                      threshold_mps2=np.array(cols["th"]), mode=np.array(cols["m"], int),
                      deploy_time_s=at(deploy_tick), deploy_reason=reason,
                      entry_time_s=at(entry_tick), peak_passed_time_s=at(peak_tick),
                      held_peak_mps2=float(cols["p"][-1]))

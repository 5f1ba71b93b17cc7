"""Preflight check: do the trigger's parameters fit this entry?

Before a run, a SIL session or a campaign, the scenario's nominal truth is
flown once without the parachute (the compiled fixed-step RK4 of
:func:`sim.campaign.design.fly_truth`, a fraction of a second) and the
flight-software parameters are compared with what it shows:

* **entry detection**: the true D/m must exceed ``onset_threshold_mps2`` for
  ``onset_time_s``, and ``min_peak_mps2`` must lie below the true peak;
* **timers**: the arm timeout (from arming) must not expire before entry is
  detected, and the backup timer (``backup_delay_s`` from detection) must not
  expire before the ratio deploy, the instant the true D/m falls to
  ``deploy_ratio (1 - aoa_bias)`` of its peak after it;
* **windows**: the peak must come ``peak_window_min_s .. peak_window_max_s``
  after detection, and the velocity lost by then (the integral of D/m) must
  lie in ``peak_velocity_loss_min/max_fraction`` of ``expected_entry_velocity_mps``;
* **design entry velocity**: ``expected_entry_velocity_mps`` within
  :data:`ENTRY_VELOCITY_TOLERANCE` of the scenario's entry velocity;
* **the box**: the nominal ratio deploy inside the ``[qualification]`` limits.

Each misfit is a warning naming the parameter, its value and what the entry
needs; ``--strict`` makes them an error (exit 2). The truth has no sensor
noise, oscillation or faults, so a clean preflight does not qualify a design
(a campaign does); a warning, though, is a misfit the nominal entry already shows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flightsw.parameters import PARAMETERS_BY_NAME
from flightsw.trigger import CommandId
from sim.campaign.design import crossing_state, detection_time, fly_truth
from sim.closedloop.scenario import Scenario
from sim.physics.dynamics import TrajectoryState, aero_conditions
from sim.physics.heating import hyperflo_reference

#: The largest fractional difference between ``expected_entry_velocity_mps`` and the
#: entry velocity that is not warned about. An engineering default, not derived: the
#: velocity-loss window scales with V_E, and the shipped windows (0.25 - 0.47 of V_E)
#: keep about this much margin to a nominal entry's loss.
ENTRY_VELOCITY_TOLERANCE = 0.05


@dataclass(frozen=True)
class Preflight:
    """The nominal truth's timeline (s from the entry state) and the warnings."""

    warnings: tuple[str, ...]
    truth: dict[str, Any] = field(default_factory=dict)


def _state_at(run: Any, t: float) -> dict[str, float]:
    """Mach and q of the truth at time ``t`` (the sample at or before it)."""
    k = max(0, min(int(np.searchsorted(run.time_s, t, side="right")) - 1,
                   run.time_s.size - 1))
    v, gamma, h = (float(x) for x in run.states[k])
    params, tables = run.plant
    aero = aero_conditions(TrajectoryState(v, gamma, h, 0.0), params, tables)
    return {"velocity_mps": v, "altitude_m": h, "mach": aero.mach,
            "dynamic_pressure_pa": aero.dynamic_pressure_pa}


def _timer_warning(run: Any, name: str, start_s: float, fires_s: float, before: str,
                   event_s: float) -> str:
    """A timer (``name``, started at ``start_s``) that fires at ``fires_s``, before the
    event it must wait for (at ``event_s``): where it would deploy, and what it needs."""
    at = _state_at(run, fires_s)
    return (f"{name} = {fires_s - start_s:g} s expires at {fires_s:.1f} s, before {before} "
            f"at {event_s:.1f} s: it would deploy at Mach {at['mach']:.1f}, "
            f"q = {at['dynamic_pressure_pa']:.0f} Pa; make it longer than "
            f"{event_s - start_s:.1f} s")


def preflight(scenario: Scenario) -> Preflight:
    """Fly the scenario's nominal truth and name every parameter that does not fit it.

    Parameters
    ----------
    scenario : Scenario
        The run's scenario (its entry, vehicle, atmosphere, parameters and box).

    Returns
    -------
    Preflight
        Warnings (empty when everything fits) and the truth's timeline.
    """
    p = scenario.fsw
    v = scenario.fsw_values
    run = fly_truth(scenario)
    warnings: list[str] = []
    peak, t_pk = run.peak_mps2, run.peak_time_s
    truth: dict[str, Any] = {"true_peak_mps2": peak, "true_peak_time_s": t_pk}
    ve = scenario.case.entry_velocity_mps
    expected = float(v.get("expected_entry_velocity_mps",
                           PARAMETERS_BY_NAME["expected_entry_velocity_mps"].default))
    if abs(expected - ve) > ENTRY_VELOCITY_TOLERANCE * ve:
        warnings.append(
            f"expected_entry_velocity_mps = {expected:.0f} m/s differs from the entry "
            f"velocity {ve:.0f} m/s by {100 * abs(expected / ve - 1):.1f}% (more than "
            f"{100 * ENTRY_VELOCITY_TOLERANCE:g}%): the peak velocity-loss window is scaled "
            "by it; set it to the entry's")
    if p.min_peak_mps2 >= peak:
        warnings.append(
            f"min_peak_mps2 = {p.min_peak_mps2:g} m/s^2 is not below the nominal true peak "
            f"{peak:.1f} m/s^2: a healthy entry's peak would be refused as implausible")
    arms = [t for t, c in scenario.commands if c == CommandId.ARM]
    if not arms:
        warnings.append("the scenario never arms the trigger (no arm command): only the "
                        "ground can deploy")
        return Preflight(tuple(warnings), truth)
    t_arm = float(min(arms))
    t_det = detection_time(run, p.onset_threshold_mps2, p.onset_ticks / p.sample_rate_hz)
    truth.update({"arm_time_s": t_arm, "detection_time_s": t_det})
    if not math.isfinite(t_det) or t_det > run.end_time_s:
        warnings.append(
            f"onset_threshold_mps2 = {p.onset_threshold_mps2:g} m/s^2 is never exceeded for "
            f"onset_time_s = {p.onset_ticks / p.sample_rate_hz:g} s (nominal true peak "
            f"{peak:.1f} m/s^2): entry would never be detected and only the arm timeout "
            "could deploy")
        return Preflight(tuple(warnings), truth)
    rate = p.sample_rate_hz
    timeout = t_arm + p.arm_timeout_ticks / rate
    if timeout <= t_det:
        warnings.append(_timer_warning(run, "arm_timeout_s", t_arm, timeout,
                                       "entry is detected", t_det))
    dt_peak = t_pk - t_det
    lo_w, hi_w = p.peak_window_min_ticks / rate, p.peak_window_max_ticks / rate
    if not lo_w <= dt_peak <= hi_w:
        warnings.append(
            f"the nominal peak comes {dt_peak:.2f} s after entry detection, outside the peak "
            f"window peak_window_min_s .. peak_window_max_s = {lo_w:g} .. {hi_w:g} s: the "
            "trigger would flag the peak as implausible")
    j0 = int(np.searchsorted(run.time_s, t_det))
    k = int(np.argmax(run.decel_mps2))
    dt = float(run.time_s[1] - run.time_s[0]) if run.time_s.size > 1 else 0.0
    loss = float(np.sum(run.decel_mps2[j0:k]) * dt) if j0 < k else 0.0
    lo_v, hi_v = p.peak_velocity_loss_min_mps, p.peak_velocity_loss_max_mps
    truth["peak_velocity_loss_mps"] = loss
    if not lo_v <= loss <= hi_v:
        warnings.append(
            f"the nominal velocity loss from detection to the peak, {loss:.0f} m/s = "
            f"{loss / expected:.3f} of expected_entry_velocity_mps, is outside "
            f"peak_velocity_loss_min/max_fraction = {lo_v / expected:g} .. {hi_v / expected:g}: "
            "the trigger would flag the peak as implausible")
    ratio = p.deploy_ratio * (1.0 - p.aoa_bias)
    box = scenario.qualification
    heat_ref = hyperflo_reference()
    cross = crossing_state(run, ratio, heat_ref, box.heating_exponent)
    backup = t_det + p.backup_delay_ticks / rate
    if cross is None:
        at = _state_at(run, min(backup, run.end_time_s))
        warnings.append(
            f"the nominal true D/m never falls to deploy_ratio x (1 - aoa_bias) = {ratio:.4f} "
            f"of its peak above {run.states[-1, 2] / 1000:.1f} km: only the backup timer "
            f"would deploy (at {backup:.1f} s, Mach {at['mach']:.1f}, "
            f"q = {at['dynamic_pressure_pa']:.0f} Pa)")
        return Preflight(tuple(warnings), truth)
    t_ratio = cross["time_s"]
    truth.update({"ratio_deploy_time_s": t_ratio, "backup_time_s": backup,
                  "ratio_deploy": cross})
    if backup <= t_ratio:
        warnings.append(_timer_warning(run, "backup_delay_s", t_det, backup,
                                       "the ratio deploy on the nominal entry", t_ratio))
    bad = [f"{lim.field} {box.limit_value(lim):.6g} ({cross[lim.quantity]:.4g})"
           for lim in box.limits if not lim.passes(cross[lim.quantity], box.limit_value(lim))]
    if bad:
        warnings.append(
            f"the nominal ratio deploy (deploy_ratio = {p.deploy_ratio:g}, at {t_ratio:.1f} s) "
            f"is outside the [qualification] box: {', '.join(bad)}; choose the ratio for "
            "this entry (`chute fsw design --mission`)")
    return Preflight(tuple(warnings), truth)

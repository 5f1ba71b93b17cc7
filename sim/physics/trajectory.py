"""Integrate an entry and find its events: the peak of sensed deceleration and
the crossing of a fraction of it after the peak.

Two integrators:

* :func:`integrate_fixed`: the fixed-step RK4 of :mod:`sim.physics.dynamics`, time as
  an integer step count (t = k dt, never accumulated), the one the closed loop
  and the campaigns use;
* :func:`integrate_reference`: scipy's adaptive DOP853 at tight tolerances with
  dense output, used to verify the first.

Events are found two ways (second note; docs/reference.md section 4): the
*continuous* crossing, located between steps by root finding on the RK4
sub-step from the last state (so it is exact to the integrator's own order),
and the *sampled* crossing, the first sample at the trigger's rate whose
deceleration is at or below the ratio times the largest sample so far, after
that sample peak (what a peak-hold trigger fed perfect data would do).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from sim.jit import compile_function
from sim.physics.dynamics import (
    DynamicsParams,
    TrajectoryState,
    aero_conditions,
    rhs,
    rk4_step,
    sensed_deceleration,
)
from sim.physics.heating import HEATING_EXPONENTS, HeatingReference, heating_ratio


@dataclass(frozen=True)
class Trajectory:
    """A fixed-step trajectory (arrays over steps k = 0..N, t = k dt).

    Attributes
    ----------
    dt_s : float
        Step, s.
    time_s, velocity_mps, flight_path_angle_rad, altitude_m, downrange_m : ndarray
        State history.
    sensed_decel_mps2 : ndarray
        D/m at each step, m/s^2.
    end_reason : str
        ``"ground"`` (reached the stop altitude: the surface, or the bottom of a
        tabulated atmosphere), ``"above_atmosphere"`` (climbed above the
        model's top), ``"time_limit"`` or ``"stop_ratio"``.
    """

    dt_s: float
    time_s: np.ndarray
    velocity_mps: np.ndarray
    flight_path_angle_rad: np.ndarray
    altitude_m: np.ndarray
    downrange_m: np.ndarray
    sensed_decel_mps2: np.ndarray
    end_reason: str

    def state(self, k: int) -> TrajectoryState:
        """The state at step k."""
        return TrajectoryState(
            float(self.velocity_mps[k]),
            float(self.flight_path_angle_rad[k]),
            float(self.altitude_m[k]),
            float(self.downrange_m[k]),
        )


def integrate_fixed(
    params: DynamicsParams,
    tables: np.ndarray,
    state0: TrajectoryState,
    dt_s: float,
    max_time_s: float,
    stop_altitude_m: float = 0.0,
    stop_after_ratio: float | None = None,
    ceiling_altitude_m: float = math.inf,
    compiled: bool = False,
) -> Trajectory:
    """Integrate with fixed-step RK4 until the ground, a time limit or a ratio.

    Parameters
    ----------
    params : DynamicsParams
        Model.
    tables : numpy.ndarray
        Its flat tables (:meth:`sim.physics.entry.EntryCase.plant`).
    state0 : TrajectoryState
        Entry state.
    dt_s : float
        Step, s (> 0).
    max_time_s : float
        Stop after this long, s.
    stop_altitude_m : float
        Stop at the first step at or below this altitude, m.
    stop_after_ratio : float, optional
        Stop once, after the peak, D/m falls below this fraction of its
        running maximum (saves integrating to the ground).
    ceiling_altitude_m : float
        Stop if the vehicle climbs above this altitude (the top of the
        atmosphere model: a skip-out is never run on extrapolated air), m.
    compiled : bool
        Run the loop (:func:`integrate_rows`) compiled with numba; the result
        is bit-identical.

    Returns
    -------
    Trajectory
    """
    if not (dt_s > 0.0 and math.isfinite(dt_s)):
        raise ValueError(f"dt_s = {dt_s!r} must be finite and > 0")
    n_max = math.ceil(max_time_s / dt_s)
    ratio = -1.0 if stop_after_ratio is None else float(stop_after_ratio)
    step = compile_function(integrate_rows) if compiled else integrate_rows
    # rows in blocks that grow: a run that stops early (the ground, the ratio) never
    # reserves max_time / dt rows
    state, a = state0, sensed_deceleration(state0, params, tables)
    running_max, index, size, parts = a, 0, 4096, []
    while True:
        out = np.empty((min(size, n_max + 1 - index), 5))
        n, code, state, a, running_max, index = step(
            params, tables, state, a, running_max, index, dt_s, n_max,
            float(stop_altitude_m), ratio, float(ceiling_altitude_m), out)
        parts.append(out[:n])
        if code != BLOCK_FULL:
            break
        size *= 2
    reason = END_REASONS[code]
    arr = np.concatenate(parts)
    n = arr.shape[0]
    states = arr[:, :4]
    decel = arr[:, 4]
    k = np.arange(n, dtype=float)
    return Trajectory(
        dt_s=dt_s,
        time_s=k * dt_s,
        velocity_mps=states[:, 0].copy(),
        flight_path_angle_rad=states[:, 1].copy(),
        altitude_m=states[:, 2].copy(),
        downrange_m=states[:, 3].copy(),
        sensed_decel_mps2=decel.copy(),
        end_reason=reason,
    )


#: How :func:`integrate_rows` stopped (index into this tuple), and its code for
#: "the block is full; call again from the state it returns".
END_REASONS = ("time_limit", "ground", "above_atmosphere", "stop_ratio")
BLOCK_FULL = len(END_REASONS)


def integrate_rows(params: DynamicsParams, tables: np.ndarray, state: TrajectoryState,
                   decel: float, running_max: float, index: int, dt_s: float, n_max: int,
                   stop_altitude_m: float, stop_after_ratio: float, ceiling_altitude_m: float,
                   out: np.ndarray) -> tuple[int, int, TrajectoryState, float, float, int]:
    """The loop of :func:`integrate_fixed` (numba-compatible), one block of rows.

    Writes rows (V, gamma, h, x, D/m) into ``out`` from step ``index`` (whose
    state and D/m are given) until a stop rule or the block's end.
    ``stop_after_ratio`` < 0 means none.

    Returns
    -------
    (rows written, code, state, D/m, running max, index)
        ``code`` indexes :data:`END_REASONS`, or is :data:`BLOCK_FULL`: then the
        state, D/m, running maximum and index are where the next block starts.
    """
    n = 0
    while n < out.shape[0]:
        row = out[n]
        row[0] = state.velocity_mps
        row[1] = state.flight_path_angle_rad
        row[2] = state.altitude_m
        row[3] = state.downrange_m
        row[4] = decel
        n += 1
        if index > 0:
            if state.altitude_m <= stop_altitude_m:
                return n, 1, state, decel, running_max, index
            if state.altitude_m > ceiling_altitude_m:
                return n, 2, state, decel, running_max, index
            if stop_after_ratio >= 0.0 and decel < stop_after_ratio * running_max:
                return n, 3, state, decel, running_max, index
        if index >= n_max:
            return n, 0, state, decel, running_max, index
        state = rk4_step(state, dt_s, params, tables)
        decel = sensed_deceleration(state, params, tables)
        if decel > running_max:
            running_max = decel
        index += 1
    return n, BLOCK_FULL, state, decel, running_max, index


@dataclass(frozen=True)
class EventPoint:
    """Conditions at an event.

    Attributes
    ----------
    time_s : float
        Time from entry, s.
    tick : int or None
        Sample index of a sampled event (None for continuous ones).
    velocity_mps, altitude_m, flight_path_angle_rad : float
        State.
    sensed_decel_mps2 : float
        D/m, m/s^2.
    mach, dynamic_pressure_pa, density_kg_m3 : float
        Free-stream conditions.
    heating_ratio_n3, heating_ratio_n3_5 : float
        Eq 4 ratio to the Hyperflo point for n = 3.0 and 3.5 (nan without a
        heating reference).
    """

    time_s: float
    tick: int | None
    velocity_mps: float
    altitude_m: float
    flight_path_angle_rad: float
    sensed_decel_mps2: float
    mach: float
    dynamic_pressure_pa: float
    density_kg_m3: float
    heating_ratio_n3: float
    heating_ratio_n3_5: float


def event_point(
    time_s: float,
    state: TrajectoryState,
    params: DynamicsParams,
    tables: np.ndarray,
    heating: HeatingReference | None,
    tick: int | None = None,
) -> EventPoint:
    """Conditions at a state (see :class:`EventPoint`)."""
    aero = aero_conditions(state, params, tables)
    if heating is None:
        h3 = h35 = math.nan
    else:
        h3 = heating_ratio(aero.density_kg_m3, state.velocity_mps, HEATING_EXPONENTS[0], heating)
        h35 = heating_ratio(aero.density_kg_m3, state.velocity_mps, HEATING_EXPONENTS[1], heating)
    return EventPoint(
        time_s=time_s,
        tick=tick,
        velocity_mps=state.velocity_mps,
        altitude_m=state.altitude_m,
        flight_path_angle_rad=state.flight_path_angle_rad,
        sensed_decel_mps2=aero.drag_per_mass_mps2,
        mach=aero.mach,
        dynamic_pressure_pa=aero.dynamic_pressure_pa,
        density_kg_m3=aero.density_kg_m3,
        heating_ratio_n3=h3,
        heating_ratio_n3_5=h35,
    )


@dataclass(frozen=True)
class TrajectoryEvents:
    """Peak and post-peak crossing, continuous and sampled.

    Attributes
    ----------
    ratio : float
        The deploy fraction of the peak.
    peak, crossing : EventPoint
        Continuous (interpolated) events; ``crossing`` is None if the
        trajectory ended first, or left the atmosphere (a skip-out: the
        deceleration falls while the capsule climbs away, which is no deploy
        point).
    peak_sampled, crossing_sampled : EventPoint
        The same on the sample grid.
    sample_rate_hz : float
        Rate of the sampled events.
    """

    ratio: float
    peak: EventPoint
    crossing: EventPoint | None
    peak_sampled: EventPoint
    crossing_sampled: EventPoint | None
    sample_rate_hz: float
    #: the trajectory ended above the atmosphere (it skipped out)
    skipped_out: bool = False


def find_events(
    trajectory: Trajectory,
    params: DynamicsParams,
    tables: np.ndarray,
    ratio: float = 0.12,
    sample_rate_hz: float = 100.0,
    heating: HeatingReference | None = None,
) -> TrajectoryEvents:
    """Locate the peak of D/m and the first post-peak crossing of ``ratio`` x peak.

    Parameters
    ----------
    trajectory : Trajectory
        From :func:`integrate_fixed`.
    params : DynamicsParams
        The model it was integrated with.
    tables : numpy.ndarray
        Its flat tables.
    ratio : float
        Fraction of the peak, in (0, 1).
    sample_rate_hz : float
        Rate of the sampled events; 1/(rate dt) must be a whole number of steps.
    heating : HeatingReference, optional
        For the heating ratios at the events.

    Returns
    -------
    TrajectoryEvents
    """
    if not (0.0 < ratio < 1.0):
        raise ValueError(f"ratio {ratio!r} must be in (0, 1)")
    dt = trajectory.dt_s
    steps_per_sample_f = 1.0 / (sample_rate_hz * dt)
    steps_per_sample = round(steps_per_sample_f)
    if steps_per_sample < 1 or abs(steps_per_sample_f - steps_per_sample) > 1e-9:
        raise ValueError(
            f"sample rate {sample_rate_hz} Hz is not a whole number of {dt} s steps"
        )
    a = trajectory.sensed_decel_mps2
    n = a.size

    def sub(k: int, tau: float) -> TrajectoryState:
        return rk4_step(trajectory.state(k), tau, params, tables)

    def decel_after(k: int) -> Callable[[float], float]:
        return lambda tau: sensed_deceleration(sub(k, tau), params, tables)

    k_pk = int(np.argmax(a))
    if 0 < k_pk < n - 1:
        # maximise on the RK4 sub-step from the step before the peak
        f = decel_after(k_pk - 1)
        res = minimize_scalar(lambda tau: -f(tau), bounds=(0.0, 2.0 * dt), method="bounded",
                              options={"xatol": 1e-10 * max(dt, 1e-3)})
        tau_pk = float(res.x)
        t_pk = (k_pk - 1) * dt + tau_pk
        peak = event_point(t_pk, sub(k_pk - 1, tau_pk), params, tables, heating)
        if peak.sensed_decel_mps2 < a[k_pk]:  # pragma: no cover - optimizer safety
            peak = event_point(k_pk * dt, trajectory.state(k_pk), params, tables, heating)
    else:
        peak = event_point(k_pk * dt, trajectory.state(k_pk), params, tables, heating)

    threshold = ratio * peak.sensed_decel_mps2
    crossing = None
    after = np.nonzero(a[k_pk:] <= threshold)[0]
    if after.size:
        j = k_pk + int(after[0])
        g = decel_after(j - 1)
        tau = brentq(lambda t: g(t) - threshold, 0.0, dt, xtol=1e-13, rtol=4 * np.finfo(float).eps)
        crossing = event_point((j - 1) * dt + tau, sub(j - 1, tau), params, tables, heating)

    samples = a[::steps_per_sample]
    s_pk = int(np.argmax(samples))
    peak_sampled = event_point(s_pk * steps_per_sample * dt,
                               trajectory.state(s_pk * steps_per_sample), params, tables,
                               heating, s_pk)
    crossing_sampled = None
    later = np.nonzero(samples[s_pk:] <= ratio * samples[s_pk])[0]
    if later.size:
        s = s_pk + int(later[0])
        crossing_sampled = event_point(s * steps_per_sample * dt,
                                       trajectory.state(s * steps_per_sample), params, tables,
                                       heating, s)
    if trajectory.end_reason == "above_atmosphere":
        return TrajectoryEvents(ratio, peak, None, peak_sampled, None, sample_rate_hz,
                                skipped_out=True)
    return TrajectoryEvents(ratio, peak, crossing, peak_sampled, crossing_sampled, sample_rate_hz)


# ------------------------------------------------------------- reference


@dataclass(frozen=True)
class ReferenceSolution:
    """An adaptive DOP853 solution with dense output.

    Attributes
    ----------
    t_end_s : float
        Final time, s.
    solution : callable
        ``solution(t) -> [V, gamma, h, x]`` (scipy OdeSolution).
    params : DynamicsParams
        The model.
    tables : numpy.ndarray
        Its flat tables.
    """

    t_end_s: float
    solution: Callable[[float], np.ndarray]
    params: DynamicsParams
    tables: np.ndarray

    def state(self, t_s: float) -> TrajectoryState:
        """The interpolated state at time t, s."""
        y = self.solution(t_s)
        return TrajectoryState(float(y[0]), float(y[1]), float(y[2]), float(y[3]))

    def sensed_decel(self, t_s: float) -> float:
        """D/m at time t, m/s^2."""
        return sensed_deceleration(self.state(t_s), self.params, self.tables)


def integrate_reference(
    params: DynamicsParams,
    tables: np.ndarray,
    state0: TrajectoryState,
    max_time_s: float,
    rtol: float = 1e-12,
    stop_altitude_m: float = 0.0,
) -> ReferenceSolution:
    """Integrate with scipy's DOP853 (adaptive, 8th order) for verification.

    Parameters
    ----------
    params : DynamicsParams
        Model.
    tables : numpy.ndarray
        Its flat tables (:meth:`sim.physics.entry.EntryCase.plant`).
    state0 : TrajectoryState
        Entry state.
    max_time_s : float
        Time limit, s.
    rtol : float
        Relative tolerance (absolute tolerances scale with it per component).
    stop_altitude_m : float
        Terminal event altitude, m.
    """

    def f(_t: float, y: np.ndarray) -> list[float]:
        d = rhs(TrajectoryState(y[0], y[1], y[2], y[3]), params, tables)
        return [d.velocity_mps, d.flight_path_angle_rad, d.altitude_m, d.downrange_m]

    def ground(_t: float, y: np.ndarray) -> float:
        return y[2] - stop_altitude_m

    ground.terminal = True  # type: ignore[attr-defined]
    atol = np.array([1e3, 1.0, 1e3, 1e3]) * rtol
    sol = solve_ivp(f, (0.0, max_time_s), list(state0), method="DOP853", rtol=rtol, atol=atol,
                    dense_output=True, events=ground)
    if sol.status < 0:
        raise RuntimeError(f"DOP853 failed: {sol.message}")
    return ReferenceSolution(float(sol.t[-1]), sol.sol, params, tables)


@dataclass(frozen=True)
class ReferenceEvents:
    """Continuous events of a reference solution."""

    peak_time_s: float
    peak_decel_mps2: float
    crossing_time_s: float | None
    crossing_state: TrajectoryState | None


def reference_events(ref: ReferenceSolution, ratio: float = 0.12,
                     grid_points: int = 20001) -> ReferenceEvents:
    """Peak and post-peak crossing of D/m on a reference solution's dense output."""
    t = np.linspace(0.0, ref.t_end_s, grid_points)
    a = np.array([ref.sensed_decel(ti) for ti in t])
    i = int(np.argmax(a))
    lo, hi = t[max(i - 1, 0)], t[min(i + 1, t.size - 1)]
    res = minimize_scalar(lambda x: -ref.sensed_decel(x), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-10})
    t_pk = float(res.x)
    a_pk = ref.sensed_decel(t_pk)
    thr = ratio * a_pk
    below = np.nonzero(a[i:] <= thr)[0]
    if not below.size:
        return ReferenceEvents(t_pk, a_pk, None, None)
    j = i + int(below[0])
    tc = brentq(lambda x: ref.sensed_decel(x) - thr, t[j - 1], t[j], xtol=1e-12)
    return ReferenceEvents(t_pk, a_pk, tc, ref.state(tc))

"""The closed loop of ARCHITECTURE.md: plant, IMU and flight software, tick by tick.

    for tick k (t = k / rate):
        commands due at k   -> flightsw.handle_command
        sample_k = imu(truth_k, k)                          sim.imu
        state, out_k = flightsw.step(state, sample_k, params)
        truth_{k+1} = rk4(truth_k, dt), dt = 1 / (rate * substeps), with the canopy
                      drag the deploy command has produced by then (inflation delay,
                      then a linear fill), so the chute acts from tick k+1

The deploy conditions are the true state at the tick the command is issued.
A run continues after the deploy to a stop condition (``stop_after_deploy_s``,
the ground or ``stop_altitude_m``, ``max_time_s``), so the canopy's effect is
in the history.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from flightsw.trigger import (
    EVENTS,
    Command,
    DeployReason,
    Inputs,
    Mode,
    event_ids,
    fault_names,
    format_event,
    handle_command,
    initial_state,
    step,
    telemetry,
)
from sim.dynamics import DynamicsParams, aero_conditions, rk4_step
from sim.heating import HEATING_EXPONENTS, heating_ratio, hyperflo_reference
from sim.imu import FaultInjection, ImuModel, ImuReader
from sim.scenario import Scenario
from sim.trajectory import integrate_fixed

_TIMING_STREAM = 1000  # stream id of the sample-jitter draws (channels are 0..2)


@dataclass(frozen=True)
class ReferencePeak:
    """The fault-free, noise-free truth peak of a scenario's case, on the sample grid."""

    tick: int
    time_s: float
    decel_mps2: float


def reference_peak(scenario: Scenario) -> ReferencePeak:
    """T_pk and the true peak D/m of the scenario's entry (no faults, no chute).

    Integrated with the run's own RK4 step and sampled at the FSW's ticks, so a
    fault timed "at T_pk" lands on the tick the closed loop will see as the peak.
    """
    rate = scenario.fsw.sample_rate_hz
    n = scenario.rk4_substeps
    params = _plant_params(scenario)
    traj = integrate_fixed(params, scenario.case.initial_state(), 1.0 / (rate * n),
                           scenario.max_time_s, stop_altitude_m=scenario.case.floor_altitude_m,
                           stop_after_ratio=0.05,
                           ceiling_altitude_m=scenario.case.atmosphere.max_altitude_m)
    decel = traj.sensed_decel_mps2[::n]
    k = int(np.argmax(decel))
    return ReferencePeak(k, k / rate, float(decel[k]))


def _plant_params(scenario: Scenario) -> DynamicsParams:
    return scenario.case.params()._replace(density_scale=scenario.density_scale)


def build_imu(scenario: Scenario, ref: ReferencePeak | None) -> ImuModel:
    """The scenario's IMU with fault windows and levels resolved against the true peak."""
    rate = scenario.fsw.sample_rate_hz
    channels = list(scenario.imu_channels)
    for c, frac in enumerate(scenario.noise_peak_fraction):
        if frac is not None:
            if ref is None:
                raise ValueError("noise_peak_fraction needs the reference peak")
            # sigma per sample = density sqrt(rate)
            density = frac * ref.decel_mps2 / math.sqrt(rate)
            channels[c] = replace(channels[c], noise_density_mps2_rthz=density)
    faults = []
    for f in scenario.faults:
        offset = 0.0
        if f.time_reference == "peak":
            if ref is None:
                raise ValueError("a fault timed from the peak needs the reference peak")
            offset = ref.time_s
        value = f.value_mps2
        if f.value_peak_fraction is not None:
            if ref is None:
                raise ValueError("value_peak_fraction needs the reference peak")
            value = f.value_peak_fraction * ref.decel_mps2
        start = round((offset + f.start_s) * rate)
        end = round((offset + f.start_s + f.duration_s) * rate) if f.duration_s < 1e5 else 2**62
        faults.append(FaultInjection(f.kind, f.channels, start, end,
                                     0.0 if value is None else value))
    return ImuModel(tuple(channels), rate, scenario.aoa, tuple(faults))


def needs_reference(scenario: Scenario) -> bool:
    """True if the scenario times or scales something by the true peak."""
    return any(f.time_reference == "peak" or f.value_peak_fraction is not None
               for f in scenario.faults) or any(
        x is not None for x in scenario.noise_peak_fraction)


@dataclass
class RunResult:
    """Outcome of one closed-loop run (SI; keys of :meth:`as_dict` carry units)."""

    scenario: str
    fsw: str
    seed: int
    run: int
    deployed: bool
    deploy_tick: int | None
    deploy_time_s: float | None
    deploy_velocity_mps: float | None
    deploy_altitude_m: float | None
    deploy_mach: float | None
    deploy_dynamic_pressure_pa: float | None
    deploy_heating_ratio: dict[str, float] | None
    deploy_reason: str
    peak_decel_mps2: float | None
    true_peak_decel_mps2: float
    true_peak_time_s: float
    true_peak_tick: int
    events: list[dict[str, Any]]
    verdicts: list[dict[str, Any]]
    faults: list[str]
    counters: dict[str, int]
    end_reason: str
    end_time_s: float
    history: dict[str, np.ndarray] | None = field(default=None, repr=False)

    @property
    def passed(self) -> bool:
        """All qualification verdicts pass."""
        return all(v["passed"] for v in self.verdicts)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready fields (``--json``); the history is left out."""
        d = {k: v for k, v in self.__dict__.items() if k != "history"}
        d["passed"] = self.passed
        return d


def run(scenario: Scenario, history: bool = False,
        step_function: Callable[..., Any] | None = None) -> RunResult:
    """Fly one closed-loop run.

    Parameters
    ----------
    scenario : Scenario
        From :func:`sim.scenario.load_scenario`.
    history : bool
        Keep per-tick arrays (time, truth, readings, filter, peak, threshold, mode).
    step_function : callable, optional
        Replacement for :func:`flightsw.step` with the same contract (e.g. its
        numba-compiled form).

    Returns
    -------
    RunResult
    """
    fsw_step = step_function or step
    p = scenario.fsw
    rate = p.sample_rate_hz
    n_sub = scenario.rk4_substeps
    dt = 1.0 / (rate * n_sub)
    case = scenario.case
    ref = reference_peak(scenario) if needs_reference(scenario) else None
    reader: ImuReader = build_imu(scenario, ref).reader(scenario.seed, scenario.run)
    jitter = scenario.sample_jitter_fraction
    timing = np.random.default_rng(np.random.SeedSequence(
        [scenario.seed, scenario.run, _TIMING_STREAM]))
    body = _plant_params(scenario)
    params_now = body
    cda_over_mass = scenario.parachute.canopy_cd_area_m2 / scenario.parachute.mass_kg
    fill = 0.0
    stop_alt = max(case.floor_altitude_m, scenario.stop_altitude_m)
    ceiling = case.atmosphere.max_altitude_m
    heat_ref = hyperflo_reference()
    commands = sorted(((round(t * rate), c) for t, c in scenario.commands), key=lambda x: x[0])
    ci = 0

    fsw = initial_state(p)
    state = case.initial_state()
    events: list[dict[str, Any]] = []
    deploy: dict[str, Any] | None = None
    true_peak = -math.inf
    true_peak_tick = 0
    hist: dict[str, list[float]] = {k: [] for k in (
        "time_s", "velocity_mps", "altitude_m", "true_decel_mps2", "reading_mps2",
        "filtered_mps2", "peak_mps2", "threshold_mps2", "mode")} if history else {}
    k = 0
    end_reason = "time_limit"
    max_ticks = math.ceil(scenario.max_time_s * rate)
    deploy_tick = -1

    def record(mask: int, tick: int) -> None:
        frame = telemetry(fsw, p)._replace(tick=tick)  # the event's own tick
        for e in event_ids(mask):
            events.append({"tick": tick, "time_s": tick / rate, "id": int(e), "name": e.name,
                           "severity": EVENTS[e].severity.name,
                           "message": format_event(e, frame)})

    while True:
        aero = aero_conditions(state, params_now)
        if deploy_tick < 0 and aero.drag_per_mass_mps2 > true_peak:
            true_peak = aero.drag_per_mass_mps2
            true_peak_tick = k
        while ci < len(commands) and commands[ci][0] <= k:
            fsw, resp = handle_command(fsw, Command(k, int(commands[ci][1])), p)
            record(resp.events, k)
            ci += 1
        sensed = aero
        if jitter > 0.0:
            delta = (2.0 * timing.random() - 1.0) * jitter / rate
            sensed = aero_conditions(rk4_step(state, delta, params_now), params_now)
        acc, valid, sat = reader.sample(k, sensed.drag_per_mass_mps2,
                                        sensed.lift_per_mass_mps2, sensed.dynamic_pressure_pa)
        dropped = scenario.frame_drop_every > 0 and k % scenario.frame_drop_every == (
            scenario.frame_drop_every - 1)
        if not dropped:
            fsw, out = fsw_step(fsw, Inputs(k, acc, valid, sat), p)
            if out.events:
                record(out.events, k)
        if deploy_tick < 0 and fsw.mode == Mode.DEPLOY_COMMANDED:
            deploy_tick = fsw.deploy_tick
            frame = telemetry(fsw, p)
            deploy = {
                "tick": deploy_tick, "time_s": deploy_tick / rate,
                "velocity_mps": state.velocity_mps, "altitude_m": state.altitude_m,
                "mach": aero.mach, "dynamic_pressure_pa": aero.dynamic_pressure_pa,
                "heating_ratio": {f"n{n:g}": heating_ratio(aero.density_kg_m3,
                                                            state.velocity_mps, n, heat_ref)
                                  for n in HEATING_EXPONENTS},
                "reason": DeployReason(fsw.deploy_reason).name.lower(),
                "peak_mps2": frame.peak_mps2,
            }
        if history:
            frame = telemetry(fsw, p)
            hist["time_s"].append(k / rate)
            hist["velocity_mps"].append(state.velocity_mps)
            hist["altitude_m"].append(state.altitude_m)
            hist["true_decel_mps2"].append(aero.drag_per_mass_mps2)
            hist["reading_mps2"].append(frame.raw_mps2)
            hist["filtered_mps2"].append(frame.filtered_mps2)
            hist["peak_mps2"].append(frame.peak_mps2)
            hist["threshold_mps2"].append(frame.threshold_mps2)
            hist["mode"].append(float(frame.mode))
        if state.altitude_m <= stop_alt:
            end_reason = "ground" if stop_alt == case.floor_altitude_m else "stop_altitude"
            break
        if state.altitude_m > ceiling:
            end_reason = "above_atmosphere"
            break
        if k >= max_ticks:
            break
        if deploy_tick >= 0 and (k - deploy_tick) / rate >= scenario.stop_after_deploy_s:
            end_reason = "after_deploy"
            break
        if deploy_tick >= 0:
            new_fill = scenario.parachute.open_fraction((k + 1 - deploy_tick) / rate)
            if new_fill != fill:
                fill = new_fill
                params_now = body._replace(parachute_cda_over_mass_m2_kg=fill * cda_over_mass)
        for _ in range(n_sub):
            state = rk4_step(state, dt, params_now)
        k += 1

    q = scenario.qualification
    verdicts = [{"name": "deployed", "limit": True, "value": deploy is not None,
                 "passed": deploy is not None}]
    if deploy is not None:
        heat = deploy["heating_ratio"][f"n{q.heating_exponent:g}"]
        verdicts += [
            _verdict("dynamic_pressure_pa", "<=", q.max_dynamic_pressure_pa,
                     deploy["dynamic_pressure_pa"]),
            _verdict("mach", "<=", q.max_mach, deploy["mach"]),
            _verdict(f"heating_ratio_n{q.heating_exponent:g}", "<=", q.max_heating_ratio, heat),
            _verdict("altitude_m", ">=", q.min_altitude_m, deploy["altitude_m"]),
        ]
    d = deploy or {}
    tel = telemetry(fsw, p)
    return RunResult(
        scenario=scenario.name, fsw=scenario.fsw_name, seed=scenario.seed, run=scenario.run,
        deployed=deploy is not None, deploy_tick=d.get("tick"), deploy_time_s=d.get("time_s"),
        deploy_velocity_mps=d.get("velocity_mps"), deploy_altitude_m=d.get("altitude_m"),
        deploy_mach=d.get("mach"), deploy_dynamic_pressure_pa=d.get("dynamic_pressure_pa"),
        deploy_heating_ratio=d.get("heating_ratio"), deploy_reason=d.get("reason", "none"),
        peak_decel_mps2=d.get("peak_mps2"), true_peak_decel_mps2=true_peak,
        true_peak_time_s=true_peak_tick / rate, true_peak_tick=true_peak_tick,
        events=events, verdicts=verdicts, faults=fault_names(fsw.faults),
        counters={"invalid_samples": tel.invalid_samples,
                  "saturated_samples": tel.saturated_samples,
                  "spikes_rejected": tel.spikes_rejected,
                  "frames_rejected": tel.frames_rejected,
                  "ticks": k + 1},
        end_reason=end_reason, end_time_s=k / rate,
        history={key: np.array(v) for key, v in hist.items()} if history else None,
    )


def _verdict(name: str, op: str, limit: float, value: float) -> dict[str, Any]:
    ok = value <= limit if op == "<=" else value >= limit
    return {"name": name, "limit": limit, "op": op, "value": value, "passed": bool(ok)}


def write_run_plot(result: RunResult, path: Any) -> None:
    """Deceleration, held peak, threshold and mode against time, deploy marked (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sim.paper import save_figure_atomic

    h = result.history
    if h is None:
        raise ValueError("write_run_plot needs a run with history=True")
    fig, (ax, axm) = plt.subplots(2, 1, figsize=(8, 6), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 1]})
    t = h["time_s"]
    ax.plot(t, h["true_decel_mps2"], "k-", lw=0.8, label="true D/m")
    ax.plot(t, h["reading_mps2"], ".", ms=1.5, color="0.6", label="selected reading")
    ax.plot(t, h["filtered_mps2"], "b-", lw=1.0, label="filtered")
    ax.plot(t, h["peak_mps2"], "g--", lw=1.0, label="held peak")
    ax.plot(t, h["threshold_mps2"], "r:", lw=1.2, label="deploy threshold")
    if result.deploy_time_s is not None:
        for a in (ax, axm):
            a.axvline(result.deploy_time_s, color="r", lw=1.0)
        ax.annotate(f"deploy ({result.deploy_reason})\nV = {result.deploy_velocity_mps:.0f} m/s",
                    (result.deploy_time_s, ax.get_ylim()[1] * 0.8), fontsize=8, color="r",
                    xytext=(5, 0), textcoords="offset points")
    ax.set_ylabel("deceleration, m/s²")
    ax.set_title(f"scenario {result.scenario}: seed {result.seed}, run {result.run}", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(True, alpha=0.3)
    axm.step(t, h["mode"], where="post")
    axm.set_yticks([m.value for m in Mode])
    axm.set_yticklabels([m.name.lower() for m in Mode], fontsize=6)
    axm.set_xlabel("time since entry state, s")
    axm.grid(True, alpha=0.3)
    save_figure_atomic(fig, path)
    plt.close(fig)

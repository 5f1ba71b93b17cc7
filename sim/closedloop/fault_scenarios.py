"""The fault scenarios (docs/flight_software.md) with their oracles (``chute scenario``).

Each scenario id runs one or more scenario files of ``configs/scenarios`` and
compares them with the nominal run (or a stated reference) through checks that
can fail: a check names what it measured, what was expected and what it got.
F11 is covered here in-process (missing frames and sample-time jitter); its
real-time part, F14 and F15 belong to the MAVLink links.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from flightsw.design import post_peak_velocity_ratio
from sim.closedloop.flight import RunResult, build_imu, reference_peak, run
from sim.closedloop.scenario import Scenario, load_scenario
from sim.config import configs_dir

_DEPLOY_EVENTS = {"DEPLOY_RATIO", "DEPLOY_BACKUP_TIMER", "DEPLOY_BACKUP_VELOCITY",
                  "DEPLOY_ARM_TIMEOUT", "DEPLOY_FORCED"}
_MODE_EVENTS = _DEPLOY_EVENTS | {"ARMED", "DISARMED", "ENTRY_DETECTED", "PEAK_PASSED"}


@dataclass(frozen=True)
class Check:
    """One oracle check."""

    name: str
    expected: str
    got: str
    passed: bool

    def as_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {"name": self.name, "expected": self.expected, "got": self.got,
                "passed": self.passed}


@dataclass(frozen=True)
class FaultCase:
    """A fault scenario: id, origin and the oracle that judges it."""

    id: str
    title: str
    oracle: Callable[[], list[Check]]


def _check(name: str, expected: str, got: Any, passed: bool) -> Check:
    return Check(name, expected, str(got), bool(passed))


def _run(name: str, history: bool = False) -> RunResult:
    return _cached_run(name, history, str(configs_dir()))


@lru_cache(maxsize=64)
def _cached_run(name: str, history: bool, _configs: str) -> RunResult:
    # keyed on the configs folder too: $CHUTE_CONFIGS may point elsewhere
    return run(load_scenario(name), history=history)


def _events(r: RunResult, name: str) -> list[dict[str, Any]]:
    return [e for e in r.events if e["name"] == name]


def _deploy_events(r: RunResult) -> list[dict[str, Any]]:
    return [e for e in r.events if e["name"] in _DEPLOY_EVENTS]


def _window_ticks(s: Scenario, index: int = 0) -> tuple[int, int]:
    imu = build_imu(s, reference_peak(s))
    f = imu.faults[index]
    return f.start_tick, f.end_tick


def _deployed(r: RunResult) -> Check:
    return _check(f"{r.scenario}: a deploy happens", "deployed", r.deploy_reason, r.deployed)


def _f1() -> list[Check]:
    r = _run("F1")
    q = load_scenario("F1").qualification
    sign = _events(r, "SIGN_FAULT")
    out = [
        _deployed(r),
        _check("F1: deploy by a backup path", "arm_timeout or backup_timer", r.deploy_reason,
               r.deploy_reason in ("arm_timeout", "backup_timer")),
        _check("F1: deploy above the minimum safe altitude", f">= {q.min_altitude_m:g} m",
               f"{r.deploy_altitude_m:.0f} m" if r.deployed else "no deploy",
               r.deployed and r.deploy_altitude_m >= q.min_altitude_m),
        _check("F1: sign fault reported at least 10 s before the backup fires",
               "SIGN_FAULT >= 10 s before the deploy",
               f"SIGN_FAULT at {sign[0]['time_s']:.2f} s, deploy at {r.deploy_time_s} s"
               if sign else "no SIGN_FAULT",
               bool(sign) and r.deployed and r.deploy_time_s - sign[0]["time_s"] >= 10.0),
    ]
    rb, nom = _run("F1b"), _run("nominal")
    out += [
        _check("F1b: the inverted channel is voted out", "CHANNEL_VOTED_OUT",
               [e["name"] for e in _events(rb, "CHANNEL_VOTED_OUT")],
               bool(_events(rb, "CHANNEL_VOTED_OUT"))),
        _check("F1b: deploy within 1 tick of nominal", f"tick {nom.deploy_tick} +- 1",
               rb.deploy_tick, rb.deployed and abs(rb.deploy_tick - nom.deploy_tick) <= 1),
    ]
    return out


def _saturation_band(s: Scenario, clip_fraction: float) -> tuple[float, float]:
    """Eq 7 velocity factors between a peak held at the clip level and the true peak."""
    f = s.fsw.deploy_threshold_factor
    return post_peak_velocity_ratio(f * clip_fraction) / post_peak_velocity_ratio(f), 1.005


def _f2() -> list[Check]:
    out: list[Check] = []
    nom = _run("nominal")
    for name in ("F2", "F2b"):
        r = _run(name)
        s = load_scenario(name)
        lo, hi = _saturation_band(s, 0.6)
        ends = [e["tick"] for e in _events(r, "SATURATION_END")]
        last_sat = max(ends) if ends else None
        ratio = r.deploy_velocity_mps / nom.deploy_velocity_mps if r.deployed else math.nan
        out += [
            _deployed(r),
            _check(f"{name}: no deploy before T_pk", f"> tick {r.true_peak_tick}",
                   r.deploy_tick, r.deployed and r.deploy_tick > r.true_peak_tick),
            _check(f"{name}: no deploy while saturated", f"after saturation ended (tick "
                   f"{last_sat})", r.deploy_tick,
                   r.deployed and last_sat is not None and r.deploy_tick > last_sat),
            _check(f"{name}: saturation flagged", "SATURATION fault", r.faults,
                   "SATURATION" in r.faults),
            _check(f"{name}: deploy velocity in the band (Eq 7 with the peak held between the "
                   "clip level and the true peak)", f"[{lo:.4f}, {hi:.4f}] x nominal",
                   f"{ratio:.4f}", lo <= ratio <= hi),
        ]
    return out


def _f3() -> list[Check]:
    r, nom = _run("F3"), _run("nominal")
    s = load_scenario("F3")
    start, end = _window_ticks(s)
    after = [e["name"] for e in r.events if e["tick"] > r.deploy_tick]
    return [
        _check("F3: the garbage starts after the deploy (precondition)",
               f"> tick {r.deploy_tick}", start, r.deployed and start > r.deploy_tick),
        _check("F3: exactly one deploy command", "1", len(_deploy_events(r)),
               len(_deploy_events(r)) == 1),
        _check("F3: deploy tick unchanged", nom.deploy_tick, r.deploy_tick,
               r.deploy_tick == nom.deploy_tick),
        _check("F3: no mode change after the deploy", "only data-quality events",
               sorted(set(after)), not (set(after) & _MODE_EVENTS)),
        _check("F3: the garbage shows in the counters and as a fault event",
               "invalid_samples > 0 and DATA_INVALID",
               f"invalid_samples {r.counters['invalid_samples']}",
               r.counters["invalid_samples"] > 0 and "DATA_INVALID" in after),
        _check("F3: held peak unchanged", f"{nom.peak_decel_mps2!r}", f"{r.peak_decel_mps2!r}",
               r.peak_decel_mps2 == nom.peak_decel_mps2 and end > start),
    ]


def _f4() -> list[Check]:
    r, ref = _run("F4"), _run("F4_reference")
    s = load_scenario("F4")
    start, _ = _window_ticks(s)
    arm = _events(r, "ARMED")
    return [
        _check("F4: the spike comes before arming (precondition)",
               f"< arm tick {arm[0]['tick'] if arm else '?'}", start,
               bool(arm) and start < arm[0]["tick"]),
        _check("F4: stored peak equals the no-spike run", f"{ref.peak_decel_mps2!r}",
               f"{r.peak_decel_mps2!r}", r.peak_decel_mps2 == ref.peak_decel_mps2),
        _check("F4: deploy tick equals the no-spike run", ref.deploy_tick, r.deploy_tick,
               r.deployed and r.deploy_tick == ref.deploy_tick),
    ]


def _f5() -> list[Check]:
    r, nom = _run("F5"), _run("nominal")
    shift = abs(r.deploy_velocity_mps / nom.deploy_velocity_mps - 1.0) if r.deployed else 1.0
    n_spikes = len(load_scenario("F5").faults)
    return [
        _deployed(r),
        _check("F5: deploy velocity shift under 1%", "< 1%", f"{shift * 100:.3f}%",
               shift < 0.01),
        _check("F5: every spike rejected as an event", f"{n_spikes} SPIKE_REJECTED",
               len(_events(r, "SPIKE_REJECTED")), len(_events(r, "SPIKE_REJECTED")) == n_spikes),
        _check("F5: the held peak is not raised by a spike", f"{nom.peak_decel_mps2!r}",
               f"{r.peak_decel_mps2!r}", r.peak_decel_mps2 == nom.peak_decel_mps2),
    ]


def noise_margin_ticks(noisy: RunResult, clean: RunResult, sigmas: float = 4.0) -> float:
    """Ticks by which noise may move a threshold crossing: sigmas * sigma_f / slope.

    sigma_f is the standard deviation of the noisy run's filtered deceleration
    about the noise-free run's, from the peak to the noise-free deploy; slope is
    the noise-free filtered deceleration's fall per tick at its deploy.
    """
    hn, hc = noisy.history, clean.history
    if hn is None or clean.deploy_tick is None or hc is None:
        raise ValueError("noise_margin_ticks needs deployed runs with history")
    k0, k1 = clean.true_peak_tick, clean.deploy_tick
    resid = hn["filtered_mps2"][k0:k1] - hc["filtered_mps2"][k0:k1]
    sigma_f = float(np.std(resid))
    slope = abs(float(hc["filtered_mps2"][k1 - 10] - hc["filtered_mps2"][k1])) / 10.0
    return sigmas * sigma_f / slope


def _f6() -> list[Check]:
    noisy = _run("F6", history=True)
    s = load_scenario("F6")
    clean = run(replace(s, noise_peak_fraction=(None,) * len(s.noise_peak_fraction)),
                history=True)
    margin = noise_margin_ticks(noisy, clean)
    err = abs(noisy.deploy_tick - clean.deploy_tick) if noisy.deployed else math.inf
    return [
        _check("F6: exactly one deploy", "1", len(_deploy_events(noisy)),
               len(_deploy_events(noisy)) == 1),
        _check("F6: deploy tick within 3 ticks + noise margin (4 sigma_f / slope) of the "
               "noise-free tick", f"|{clean.deploy_tick} - tick| <= {3 + margin:.1f}",
               f"{noisy.deploy_tick} (error {err})", err <= 3 + margin),
        _check("F6: by the ratio, not a backup", "ratio", noisy.deploy_reason,
               noisy.deploy_reason == "ratio"),
    ]


F7_PHASES = 12


def _f7() -> list[Check]:
    from flightsw.parameters import build_params

    s = load_scenario("F7")
    nominal = load_scenario("nominal")
    unbiased_values = {**nominal.fsw_values, "aoa_bias": 0.0}
    reference = run(replace(nominal, fsw=build_params(unbiased_values)))
    worst = 0.0
    worst_unbiased = 0.0
    for i in range(F7_PHASES):
        aoa = replace(s.aoa, phase_rad=2.0 * math.pi * i / F7_PHASES)
        r = run(replace(s, aoa=aoa))
        worst = max(worst, r.deploy_velocity_mps or math.inf)
        ru = run(replace(s, aoa=aoa, fsw=build_params({**s.fsw_values, "aoa_bias": 0.0})))
        worst_unbiased = max(worst_unbiased, ru.deploy_velocity_mps or math.inf)
    v0 = reference.deploy_velocity_mps
    return [
        _check(f"F7: worst deploy velocity over {F7_PHASES} phases, biased ratio "
               f"{s.fsw.deploy_ratio:g} x (1 - {s.fsw.aoa_bias:g})",
               f"<= {v0 * 1.005:.2f} m/s (unbiased 12%, no oscillation, +0.5%)",
               f"{worst:.2f} m/s ({worst / v0:.4f} x; unbiased trigger under the same "
               f"oscillation: {worst_unbiased / v0:.4f} x)", worst <= v0 * 1.005),
    ]


F8_CASES = ("F8_density_low", "F8_density_high", "F8_g_troposphere", "F8_lift")


def _f8() -> list[Check]:
    out = []
    for name in F8_CASES:
        r = _run(name)
        failed = [v["name"] for v in r.verdicts if not v["passed"]]
        out += [
            _check(f"{name}: deploy inside the qualification box, above the minimum altitude",
                   "all verdicts pass", failed or "all pass", r.deployed and not failed),
            _check(f"{name}: no fault logic trips", "no faults, deploy by ratio",
                   f"faults {r.faults}, {r.deploy_reason}",
                   not r.faults and r.deploy_reason == "ratio"),
        ]
    g = _run("F8_g_troposphere")
    trop = load_scenario("F8_g_troposphere").case.atmosphere.model.tropopause_altitude_m
    out.append(_check("F8_g_troposphere: the deploy is in the troposphere (precondition)",
                      f"< {trop:.0f} m", f"{g.deploy_altitude_m:.0f} m",
                      g.deployed and g.deploy_altitude_m < trop))
    return out


def _f9() -> list[Check]:
    r, rb = _run("F9"), _run("F9b")
    return [
        _deployed(r),
        _check("F9: the expected-window check reports the common-mode scale error",
               "PEAK_OUTSIDE_VELOCITY_WINDOW or PEAK_OUTSIDE_TIME_WINDOW",
               [e["name"] for e in r.events if e["name"].startswith("PEAK_OUTSIDE")],
               any(e["name"].startswith("PEAK_OUTSIDE") for e in r.events)),
        _deployed(rb),
        _check("F9b: a common sign flip deploys by a backup path with the fault flagged",
               "backup path and SIGN fault", f"{rb.deploy_reason}, faults {rb.faults}",
               rb.deploy_reason in ("arm_timeout", "backup_timer") and "SIGN" in rb.faults),
    ]


def _f10() -> list[Check]:
    r, nom = _run("F10"), _run("nominal")
    start, end = _window_ticks(load_scenario("F10"))
    out = [
        _check("F10: stale channel flagged", "CHANNEL_STALE", r.faults,
               bool(_events(r, "CHANNEL_STALE"))),
        _check("F10: no deploy on stale data", f"outside ticks [{start}, {end})", r.deploy_tick,
               r.deployed and not start <= r.deploy_tick < end),
        _check("F10: deploy within 1 tick of nominal", f"{nom.deploy_tick} +- 1", r.deploy_tick,
               r.deployed and abs(r.deploy_tick - nom.deploy_tick) <= 1),
    ]
    rb = _run("F10b")
    sb = load_scenario("F10b")
    start, end = _window_ticks(sb)
    p = sb.fsw
    # after the data resumes, the trigger needs the filter, the peak confirmation and the vote
    slack = p.filter_length + p.peak_confirm_ticks + p.deploy_vote_n
    out += [
        _check("F10b: dropout flagged", "DATA_INVALID", [e["tick"] for e in
                                                         _events(rb, "DATA_INVALID")],
               any(e["tick"] == start for e in _events(rb, "DATA_INVALID"))),
        _check("F10b: no deploy during the dropout", f"not in [{start}, {end})", rb.deploy_tick,
               rb.deployed and not start <= rb.deploy_tick < end),
        _check("F10b: deploy after recovery, within filter + confirm + vote ticks",
               f"[{end}, {end + slack}]", rb.deploy_tick,
               rb.deployed and end <= rb.deploy_tick <= end + slack),
        _check("F10b: deploy velocity at or below nominal (conservative)",
               f"<= {nom.deploy_velocity_mps:.2f} m/s", f"{rb.deploy_velocity_mps:.2f} m/s",
               rb.deployed and rb.deploy_velocity_mps <= nom.deploy_velocity_mps),
    ]
    return out


def _f11() -> list[Check]:
    r, nom = _run("F11"), _run("nominal")
    s = load_scenario("F11")
    rate = s.fsw.sample_rate_hz
    bound = (1.0 + s.sample_jitter_fraction) / rate
    err = abs(r.deploy_time_s - nom.deploy_time_s) if r.deployed else math.inf
    f1 = _run("F1")
    f1_drops = run(replace(load_scenario("F1"), frame_drop_every=s.frame_drop_every))
    return [
        _check("F11: deploy time error <= 1 period + jitter bound", f"<= {bound:.4f} s",
               f"{err:.4f} s", err <= bound),
        _check("F11: timers count sample ticks, not loop iterations (F1's arm timeout with "
               f"1 frame in {s.frame_drop_every} missing)", f"tick {f1.deploy_tick} +- 1",
               f1_drops.deploy_tick,
               f1_drops.deployed and abs(f1_drops.deploy_tick - f1.deploy_tick) <= 1),
    ]


def _f12() -> list[Check]:
    r = _run("F12")
    arm = _events(r, "ARMED")
    return [
        _check("F12: armed after T_pk (precondition)", f"> tick {r.true_peak_tick}",
               arm[0]["tick"] if arm else "never", bool(arm) and arm[0]["tick"] > r.true_peak_tick),
        _deployed(r),
        _check("F12: flagged (no rise seen after arming)", "LATE_ARM_NO_RISE",
               r.faults, bool(_events(r, "LATE_ARM_NO_RISE"))),
        _check("F12: fallback by timer, never the ratio", "backup_timer", r.deploy_reason,
               r.deploy_reason == "backup_timer"),
        _check("F12: never before T_pk", f"> tick {r.true_peak_tick}", r.deploy_tick,
               r.deployed and r.deploy_tick > r.true_peak_tick),
    ]


def write_f13_configs(directory: Path) -> Path:
    """F13's bad files: a ratio as a percentage, a key in a unit that does not exist,
    and an entry velocity in ft/s under a m/s key. Returns the scenario path."""
    fsw = directory / "fsw_bad.toml"
    fsw.write_text("deploy_ratio = 12\nonset_threshold_g = 3.0\n")
    scn = directory / "scenario_bad.toml"
    scn.write_text(f'base = "nominal"\nfsw = "{fsw}"\n[entry]\nvelocity_mps = 25000.0\n')
    return scn


def f13_message_checks(label: str, text: str) -> list[Check]:
    return [
        _check(f"F13 ({label}): the ratio given as a percentage is named with its range",
               "'deploy_ratio' = 12 ... (0, 1) ... percentage",
               "named" if "'deploy_ratio' = 12" in text else "not named",
               "'deploy_ratio' = 12" in text and "(0, 1)" in text and "percentage" in text),
        _check(f"F13 ({label}): the key in the wrong unit is named", "'onset_threshold_g'",
               "named" if "'onset_threshold_g'" in text else "not named",
               "'onset_threshold_g'" in text),
        _check(f"F13 ({label}): the entry velocity in ft/s under a m/s key is named with its "
               "range", "'velocity_mps' = 25000.0 ... (0, 20000]",
               "named" if "'velocity_mps' = 25000.0" in text else "not named",
               "'velocity_mps' = 25000.0" in text and "20000]" in text),
    ]


def _f13() -> list[Check]:
    """The loader's half of F13; the command line's half (``chute run`` exits 2 and
    writes nothing) is checked by the CLI itself and passed to :func:`run_fault_case`."""
    from sim.config import ConfigError

    with tempfile.TemporaryDirectory() as tmp:
        scn = write_f13_configs(Path(tmp))
        try:
            load_scenario(scn)
            text, raised = "", False
        except ConfigError as exc:
            text, raised = str(exc), True
    return [_check("F13 (loader): rejected with a ConfigError", "ConfigError",
                   "raised" if raised else "loaded", raised),
            *f13_message_checks("loader", text)]


FAULT_CASES: dict[str, FaultCase] = {c.id: c for c in (
    FaultCase("F1", "Genesis 2004: every channel's sign inverted (F1b: one of three)", _f1),
    FaultCase("F2", "Schiaparelli 2016: saturation at 60% of the peak for 2 s around T_pk "
              "(F2b: then held 1 s)", _f2),
    FaultCase("F3", "Schiaparelli: garbage on all channels after the deploy", _f3),
    FaultCase("F4", "Mars Polar Lander 1999: a spike before arming", _f4),
    FaultCase("F5", "aeroshell/mortar shocks: spikes of 1.2x the peak at T_pk + 5 s", _f5),
    FaultCase("F6", "ArduPilot debounce: noise of 2% of the peak through the threshold", _f6),
    FaultCase("F7", "the note: 20 deg angle-of-attack oscillation, phases swept", _f7),
    FaultCase("F8", "Phoenix, InSight: density +-8%, a G-troposphere deploy, L/D 0.1", _f8),
    FaultCase("F9", "Genesis: common +30% scale error (F9b: common sign flip)", _f9),
    FaultCase("F10", "a channel stuck 5 s around T_pk (F10b: all drop out after T_pk)", _f10),
    FaultCase("F11", "timing: 1 frame in 50 missing, +-20% sample jitter (in-process part)",
              _f11),
    FaultCase("F12", "Huygens-style arming: the arm command after T_pk", _f12),
    FaultCase("F13", "Mars Climate Orbiter: a value in the wrong unit, a ratio as a percentage",
              _f13),
)}


def run_fault_case(case_id: str, extra_checks: Sequence[Check] = ()) -> dict[str, Any]:
    """Run a fault scenario's oracle: ``{id, title, passed, checks}``.

    ``extra_checks`` are appended to the oracle's: what a caller outside ``sim`` checked
    of the same case (the CLI's exit code and files for F13).
    """
    case = FAULT_CASES[case_id]
    checks = [*case.oracle(), *extra_checks]
    return {"id": case.id, "title": case.title, "passed": all(c.passed for c in checks),
            "checks": [c.as_dict() for c in checks]}

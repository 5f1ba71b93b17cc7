"""Closed loop: nominal runs against Eq 7 with the computed sampling and filter
delay, determinism, the parachute, and the fault scenarios with their oracles."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from flightsw import build_params
from sim.closedloop.fault_scenarios import FAULT_CASES, run_fault_case
from sim.closedloop.flight import run
from sim.closedloop.scenario import load_scenario
from sim.physics.allen_eggers import velocity_ratios
from sim.physics.atmosphere import load_atmosphere
from sim.physics.entry import EntryCase


def expected_deploy_tick(truth: np.ndarray, p) -> int:
    """The deploy tick the trigger's definitions give on noise-free sampled truth:
    median-of-N filter, held peak = running max of the persistence-window minimum,
    then the first tick with M of the last N filtered samples <= factor x held peak,
    after the peak has passed."""
    n = len(truth)
    f = np.array([np.median(truth[max(0, k - p.filter_length + 1):k + 1]) for k in range(n)])
    w = p.peak_persistence_ticks
    sustained = np.array([f[k - w + 1:k + 1].min() if k >= w - 1 else 0.0 for k in range(n)])
    held = np.maximum.accumulate(sustained)
    k_peak = int(np.argmax(truth))
    votes = f <= p.deploy_threshold_factor * held
    for k in range(k_peak, n):
        if votes[max(k_peak, k - p.deploy_vote_n + 1):k + 1].sum() >= p.deploy_vote_m:
            return k
    raise AssertionError("no crossing")


@pytest.mark.parametrize("atmosphere,angle", [("J-exp", -60.0), ("G-exp", -90.0),
                                              ("H-exp", -40.0)])
def test_nominal_deploy_agrees_with_eq7_within_the_computed_delay(atmosphere, angle) -> None:
    base = load_scenario("nominal")
    case = EntryCase(load_atmosphere(atmosphere), base.case.vehicle,
                     base.case.entry_velocity_mps, math.radians(angle),
                     base.case.entry_altitude_m, gravity_model="none", flat_planet=True)
    # a long pulse (H at -40 deg) crosses 12% more than 25 s after entry: move the backup
    fsw = build_params({**base.fsw_values, "backup_delay_s": 100.0})
    s = replace(base, case=case, fsw=fsw, commands=((0.0, base.commands[0][1]),))
    r = run(s, history=True)
    h = r.history
    truth = h["true_decel_mps2"]
    p = s.fsw
    k_exp = expected_deploy_tick(truth, p)
    assert r.deploy_reason == "ratio" and r.deploy_tick == k_exp
    # Eq 7 at the threshold actually used (factor x held / true peak) brackets the deploy:
    # the deploy comes after the continuous crossing by at most the filter and vote delay
    ve = case.entry_velocity_mps
    ratio_used = p.deploy_threshold_factor * r.peak_decel_mps2 / r.true_peak_decel_mps2
    v_cross = velocity_ratios(ratio_used).post_peak * ve
    delay = (p.filter_length - 1) // 2 + p.deploy_vote_m  # median lag + votes to collect
    v = h["velocity_mps"]
    dv_per_tick = v[r.deploy_tick - 1] - v[r.deploy_tick]
    assert v_cross - (delay + 1) * dv_per_tick <= r.deploy_velocity_mps <= v_cross + 1e-6 * ve


def test_runs_are_bit_identical_for_a_seed_and_differ_across_seeds() -> None:
    s = load_scenario("F6")
    a, b = run(s).as_dict(), run(s).as_dict()
    assert a == b
    c = run(s.with_overrides(seed=2)).as_dict()
    assert c["deploy_velocity_mps"] != a["deploy_velocity_mps"]


def test_parachute_slows_the_vehicle_after_inflation() -> None:
    s = load_scenario("nominal")
    with_chute = run(s, history=True)
    without = run(replace(s, parachute=replace(s.parachute, canopy_cd_area_m2=0.0)),
                  history=True)
    k = with_chute.deploy_tick
    d = int(s.parachute.inflation_delay_s * s.fsw.sample_rate_hz)
    vw, vo = with_chute.history["velocity_mps"], without.history["velocity_mps"]
    assert vw[k + d] == vo[k + d]  # nothing before the inflation delay
    assert vw[k + 1000] < 0.7 * vo[k + 1000]
    assert with_chute.end_reason == "after_deploy"


@pytest.mark.parametrize("case_id", list(FAULT_CASES))
def test_fault_scenario_oracles_pass(case_id: str) -> None:
    from chute.cli import f13_command_line_checks

    result = run_fault_case(case_id, f13_command_line_checks() if case_id == "F13" else ())
    failed = [c for c in result["checks"] if not c["passed"]]
    assert result["checks"] and not failed, failed
    if case_id == "F13":  # both halves: the loader's and the command line's
        names = [c["name"] for c in result["checks"]]
        assert any("(loader)" in n for n in names) and any("(chute run)" in n for n in names)


def test_compiled_step_flies_the_same_closed_loop() -> None:

    s = load_scenario("F6")  # noise exercises every branch of the vote
    assert run(s, compiled=True).as_dict() == run(s).as_dict()


@pytest.mark.parametrize("case_id,broken", [
    ("F5", 'filter_kind = "none"\npeak_persistence_s = 0.01\n'),  # spikes become the peak
    ("F7", "aoa_bias = 0.0\n"),  # the unbiased trigger fires fast under the oscillation
    ("F9", "peak_velocity_loss_max_fraction = 2.0\n"),  # the window can no longer see it
])
def test_oracles_fail_when_the_trigger_is_broken(case_id, broken, config_copy) -> None:
    default = config_copy / "fsw" / "default.toml"
    kept = [ln for ln in default.read_text().splitlines()
            if ln.split("=")[0].strip() not in {b.split("=")[0].strip()
                                                for b in broken.splitlines()}]
    default.write_text("\n".join(kept) + "\n" + broken)
    assert run_fault_case(case_id)["passed"] is False

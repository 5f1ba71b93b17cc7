"""The design's ratio scan, vectorised and compiled (issue 27), against the scalar search it
replaced: the same crossing states and reading factors to the bit, and the same designed
values as the per-run, per-ratio interpreted design wrote."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.campaign.design import crossing_states, design
from sim.campaign.spec import load_campaign, run_scenario
from sim.closedloop.scenario import load_scenario, parse_settings
from sim.jit import compile_function
from sim.physics.dynamics import TrajectoryState, aero_conditions
from sim.physics.heating import heating_ratio, hyperflo_reference
from sim.sensors.imu import AoaModel, cycle_mean_factors

HEAT = hyperflo_reference()


def scalar_crossing(time: np.ndarray, decel: np.ndarray, states: np.ndarray, plant: tuple,
                    ratio: float, exponent: float) -> dict[str, float] | None:
    """The oracle: the first post-peak sample at or below the level by a comparison of every
    sample, the state between it and the one before, and the conditions there, all in
    Python floats (the search the design made for every run and ratio before issue 27)."""
    params, tables = plant
    k = int(np.argmax(decel))
    peak = float(decel[k])
    level = ratio * peak
    after = np.nonzero(decel[k:] <= level)[0]
    if after.size == 0:
        return None
    j = k + int(after[0])
    d0, d1 = float(decel[j - 1]), float(decel[j])
    w = 0.0 if d0 == d1 else (d0 - level) / (d0 - d1)
    s = [float(states[j - 1, c]) + w * (float(states[j, c]) - float(states[j - 1, c]))
         for c in range(3)]
    t = float(time[j - 1]) + w * (float(time[j]) - float(time[j - 1]))
    aero = aero_conditions(TrajectoryState(s[0], s[1], s[2], 0.0), params, tables)
    return {"time_s": t, "velocity_mps": s[0], "altitude_m": s[2], "mach": aero.mach,
            "dynamic_pressure_pa": aero.dynamic_pressure_pa,
            "heating_ratio": heating_ratio(aero.density_kg_m3, s[0], exponent, HEAT)}


@pytest.fixture(scope="module")
def truth():
    """A real corridor run's truth (the compiled RK4), to graft synthetic pulses onto."""
    from sim.campaign.design import fly_truth

    spec = load_campaign("pathfinder-class", runs=2)
    return fly_truth(run_scenario(spec, 1))


def _with_pulse(run, decel: np.ndarray):
    """``run`` with its D/m replaced (its states kept)."""
    return dataclasses.replace(run, decel_mps2=decel, peak_mps2=float(decel.max()))


def test_the_corridors_crossings_equal_the_scalar_search_bit_for_bit(truth) -> None:
    ratios = np.geomspace(0.001, 0.999, 300)
    cols, hit = crossing_states(truth, ratios, HEAT, 3.0)
    assert hit.any() and not hit.all()  # the floor cuts the smallest ratios off
    for i, r in enumerate(ratios):
        want = scalar_crossing(truth.time_s, truth.decel_mps2, truth.states, truth.plant,
                               float(r), 3.0)
        assert bool(hit[i]) == (want is not None), r
        if want is not None:
            for k, v in want.items():
                assert cols[k][i] == v, (r, k)
        else:
            assert all(math.isnan(cols[k][i]) for k in cols)


@settings(max_examples=40, deadline=None)
@given(bumps=st.lists(st.tuples(st.floats(0.05, 0.95), st.floats(-0.3, 0.3),
                                st.floats(0.002, 0.05)), max_size=6),
       ratios=st.lists(st.floats(1e-4, 0.999), min_size=1, max_size=20),
       flat=st.integers(0, 40))
def test_a_pulse_that_rises_again_after_its_peak_is_crossed_where_it_first_falls(
        truth, bumps, ratios, flat) -> None:
    """The binary search over the running minimum finds the first sample at or below the
    level however the pulse wanders after its peak (rises, plateaus, equal samples)."""
    n = truth.decel_mps2.size
    x = np.linspace(0.0, 1.0, n)
    decel = truth.decel_mps2.copy()
    k = int(np.argmax(decel))
    for centre, height, width in bumps:
        decel = decel * (1.0 + height * np.exp(-0.5 * ((x - centre) / width) ** 2))
    decel = np.minimum(decel, 0.99 * decel.max()) if flat else decel  # a flat-topped peak
    if flat and k + flat < n:
        decel[k + 1:k + flat] = decel[k + flat]  # a plateau after the peak: equal samples
    run = _with_pulse(truth, decel)
    r = np.array(ratios)
    cols, hit = crossing_states(run, r, HEAT, 3.5)
    for i, ratio in enumerate(ratios):
        want = scalar_crossing(run.time_s, decel, run.states, run.plant, ratio, 3.5)
        assert bool(hit[i]) == (want is not None)
        if want is not None:
            assert {k: cols[k][i] for k in want} == want


@pytest.mark.parametrize("law", ["axial_force", "cosine", "force_direction"])
def test_the_compiled_cycle_mean_equals_the_interpreted_one(law: str) -> None:
    table = ()
    if law == "force_direction":
        sc = load_scenario("pathfinder_class")
        table = sc.case.vehicle.force_direction
        assert table is not None
    q = np.array([0.0, 1.0, 37.5, 480.0, 5e3, 2.2e4, 1e6])
    for amplitude, q_ref in ((0.0, 0.0), (math.radians(5.0), 0.0), (math.radians(5.0), 5e3),
                             (math.radians(30.0), 5e3)):
        aoa = AoaModel(amplitude_rad=amplitude, frequency_hz=1.0,
                       reference_dynamic_pressure_pa=q_ref, law=law,
                       force_table=tuple(table))
        got = compile_function(cycle_mean_factors)(aoa.params(), q, 256)
        want = [aoa.cycle_mean_reading(float(v)) for v in q]
        assert got.tolist() == want, (law, amplitude, q_ref)


#: What the per-run, per-ratio interpreted design (before issue 27) wrote for the example
#: corridors at 60 runs: every designed value, to its digits in the file. Their entries
#: were then flown as given (relative); issue 28 converts them from inertial, so the pin
#: flies them as they were (:data:`CORRIDOR_AS_PINNED`). Issue 30 made the density
#: perturbation's factor lognormal (it was Gaussian, 1 + sigma z): the corridor changed, and
#: the values that moved are re-pinned from the compiled design (pathfinder-class: the
#: velocity-loss window 0.2171-0.5382 -> 0.2169-0.5386, peak_window_max_s 41.67 -> 41.66;
#: viking-class: backup 92.5 -> 92.6 s, min peak 54.8 -> 54.7, onset 11.0 -> 10.9, window
#: 0.2341-0.5279 -> 0.2344-0.5284, 18.96-38.75 s -> 19.04-38.82 s). The ratio, the bias
#: and the timers' derivation did not change.
DESIGNED_BEFORE = {
    "pathfinder-class": {
        "aoa_bias": -0.0007, "arm_timeout_s": 167.9, "backup_delay_s": 130.9,
        "deploy_ratio": 0.05156, "expected_entry_velocity_mps": 7259.6, "min_peak_mps2": 75.3,
        "onset_threshold_mps2": 15.1, "peak_velocity_loss_max_fraction": 0.5386,
        "peak_velocity_loss_min_fraction": 0.2169, "peak_window_max_s": 41.66,
        "peak_window_min_s": 19.74},
    "viking-class": {
        "aoa_bias": -0.0005, "arm_timeout_s": 144.6, "backup_delay_s": 92.6,
        "deploy_ratio": 0.09428, "expected_entry_velocity_mps": 4699.6, "min_peak_mps2": 54.7,
        "onset_threshold_mps2": 10.9, "peak_velocity_loss_max_fraction": 0.5284,
        "peak_velocity_loss_min_fraction": 0.2344, "peak_window_max_s": 38.82,
        "peak_window_min_s": 19.04},
}


#: The settings that fly each corridor as it was when :data:`DESIGNED_BEFORE` was written
CORRIDOR_AS_PINNED = {"pathfinder-class": ("entry.frame=relative",),
                      "viking-class": ("entry.frame=relative",)}


@pytest.mark.slow
@pytest.mark.parametrize("mission", sorted(DESIGNED_BEFORE))
def test_the_design_writes_what_the_interpreted_design_wrote(mission: str) -> None:
    d = design(load_campaign(mission, runs=60,
                             overrides=parse_settings(list(CORRIDOR_AS_PINNED[mission]))))
    assert {k: d.parameters[k] for k in DESIGNED_BEFORE[mission]} == DESIGNED_BEFORE[mission]


def test_the_corridor_flown_on_threads_is_the_corridor_flown_in_order() -> None:
    """The truth flights on every core (the compiled loop releases the GIL) give the runs
    in run order, each to the bit, as one thread does."""
    from sim.campaign.design import fly_corridor

    spec = load_campaign("pathfinder-class", runs=9)
    serial = fly_corridor(spec, threads=1).runs
    threaded = fly_corridor(spec, threads=4).runs
    assert len(serial) == len(threaded) == 9
    for a, b in zip(serial, threaded, strict=True):
        assert a.scenario == b.scenario
        assert a.decel_mps2.tobytes() == b.decel_mps2.tobytes()
        assert a.states.tobytes() == b.states.tobytes()
        assert (a.peak_mps2, a.peak_q_pa, a.peak_factor, a.end_time_s) == (
            b.peak_mps2, b.peak_q_pa, b.peak_factor, b.end_time_s)


#: The Pathfinder-class corridor at a 1.0 deg 3-sigma in flight-path angle (issue 30).
WIDE = ("dispersions.entry_flight_path_angle_deg.std=0.3333",
        "dispersions.entry_flight_path_angle_deg.low=-15.56",
        "dispersions.entry_flight_path_angle_deg.high=-12.56")


@pytest.mark.slow
def test_a_wide_corridor_takes_the_sensed_velocity_backup() -> None:
    """At 1.0 deg 3-sigma no timer fits between the healthy deploys and the fall through
    the floor; the sensed velocity loss does (Allen-Eggers: the speed at a deceleration
    ratio is a fixed fraction of V_E whatever the angle), and the design says so."""
    from sim.campaign.design import DesignInfeasibleError

    spec = load_campaign("pathfinder-class", runs=200, overrides=parse_settings(list(WIDE)))
    d = design(spec)
    assert d.parameters["backup_kind"] == "sensed_velocity"
    rooms = d.rationale["backup_kind"]["rooms"]
    assert rooms["entry_timer"] is None and rooms["peak_timer"] is None
    assert rooms["sensed_velocity"] > 0.0
    w = d.rationale["backup_velocity_loss_fraction"]
    assert w["earliest_admissible"] < d.parameters["backup_velocity_loss_fraction"] < (
        w["latest_admissible"])
    # the entry timer is the fail-safe, after every healthy ratio deploy
    assert d.parameters["backup_delay_s"] > d.rationale["backup_delay_s"][
        "earliest_admissible_s"]
    with pytest.raises(DesignInfeasibleError):  # the timers alone: no design
        design(spec, backups=("entry_timer", "peak_timer"))


def test_a_narrow_corridor_keeps_the_entry_timer() -> None:
    d = design(load_campaign("pathfinder-class", runs=60))
    assert d.parameters["backup_kind"] == "entry_timer"
    assert d.rationale["backup_kind"]["rooms"]["entry_timer"] > 0.0
    assert "backup_velocity_loss_fraction" not in d.parameters or d.parameters[
        "backup_velocity_loss_fraction"] == d.starting.get("backup_velocity_loss_fraction")


def test_the_design_knows_every_backup_the_flight_software_has() -> None:
    from flightsw import BackupKind
    from flightsw.parameters import PARAMETERS_BY_NAME
    from sim.campaign.design import BACKUPS

    names = [k.name.lower() for k in sorted(BackupKind)]
    assert list(BACKUPS) == names == list(PARAMETERS_BY_NAME["backup_kind"].choices)
    for param, _, _ in BACKUPS.values():
        assert param in PARAMETERS_BY_NAME

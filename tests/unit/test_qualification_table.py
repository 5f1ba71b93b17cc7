"""The qualification box as one table (sim.closedloop.scenario.QUALIFICATION_TABLE): every
limit of the Qualification record is in it once, and every consumer (a run's verdicts,
the campaign's columns and failure reasons, the summaries, the design's margins, the
plots) follows it rather than a copy of its own."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.campaign.design import LIMITS, margins
from sim.campaign.results import VERDICT_COLUMNS
from sim.campaign.runner import result_columns
from sim.closedloop.flight import qualification_verdicts, run
from sim.closedloop.loop import FlightOutcome
from sim.closedloop.scenario import QUALIFICATION_TABLE, Qualification, load_scenario

#: Qualification fields that are not limits (what the limits are evaluated with)
NOT_LIMITS = {"heating_exponent", "site_elevation_m"}


def test_every_limit_of_the_record_is_in_the_table_once() -> None:
    fields = {f.name for f in dataclasses.fields(Qualification)} - NOT_LIMITS
    assert sorted(lim.field for lim in QUALIFICATION_TABLE) == sorted(fields)
    for attr in ("name", "verdict_column"):
        names = [getattr(lim, attr) for lim in QUALIFICATION_TABLE]
        assert len(set(names)) == len(names), attr
    assert all(lim.direction in ("max", "min") for lim in QUALIFICATION_TABLE)


def test_the_consumers_take_the_tables_limits() -> None:
    assert VERDICT_COLUMNS == tuple((lim.verdict_column, lim.field)
                                    for lim in QUALIFICATION_TABLE)
    assert [row[0] for row in LIMITS] == [lim.name for lim in QUALIFICATION_TABLE]
    # the inflation floor is among the design's limits (it drifted out once)
    assert "min_dynamic_pressure_pa" in {row[4] for row in LIMITS}


def _box(**kw: float) -> Qualification:
    base = {"max_dynamic_pressure_pa": 800.0, "max_mach": 2.0, "max_heating_ratio": 1.0,
            "heating_exponent": 3.0, "min_altitude_m": 5000.0,
            "min_dynamic_pressure_pa": 250.0}
    return Qualification(**{**base, **kw})


values = st.floats(min_value=0.0, max_value=1e5, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(q=values, mach=values, heat=values, h=values)
def test_a_verdict_passes_exactly_when_its_margin_is_not_negative(
        q: float, mach: float, heat: float, h: float) -> None:
    box = _box()
    deploy = {"dynamic_pressure_pa": q, "mach": mach, "heating_ratio": heat, "altitude_m": h}
    verdicts = dict(qualification_verdicts(
        True, deploy, {lim.field: box.limit_value(lim) for lim in box.limits}))
    for lim in box.limits:
        value, limit = deploy[lim.quantity], box.limit_value(lim)
        assert verdicts[lim.name] == (lim.margin(value, limit) >= 0.0), lim.name
        assert verdicts[lim.name] == (value <= limit if lim.direction == "max"
                                      else value >= limit)


def test_nothing_deployed_fails_every_limit_and_nan_never_passes() -> None:
    box = _box()
    nan = {"dynamic_pressure_pa": math.nan, "mach": math.nan, "heating_ratio": math.nan,
           "altitude_m": math.nan}
    limits = {lim.field: box.limit_value(lim) for lim in box.limits}
    assert not any(v for _, v in qualification_verdicts(True, nan, limits)[1:])
    ok = {"dynamic_pressure_pa": 500.0, "mach": 1.5, "heating_ratio": 0.5, "altitude_m": 9e3}
    assert not any(v for _, v in qualification_verdicts(False, ok, limits))


def test_a_floor_of_zero_is_no_floor_in_the_margins() -> None:
    box = _box(min_dynamic_pressure_pa=0.0)
    m = margins({lim.name: np.array([1.0, 2.0]) for lim in box.limits}, box)
    assert m["min_dynamic_pressure_pa"]["margin"] == math.inf


@pytest.mark.parametrize("breaks, reason", [
    ({"deploy_mach": 2.5}, "violates_mach"),
    ({"deploy_heating_ratio_n3": 1.5}, "violates_heating_ratio_n3"),
    ({"deploy_altitude_m": 4000.0}, "violates_altitude_m"),
    ({"deploy_dynamic_pressure_pa": 100.0}, "violates_min_dynamic_pressure_pa"),
    # the first failing limit in the table's order names the failure
    ({"deploy_dynamic_pressure_pa": 900.0, "deploy_mach": 2.5},
     "violates_dynamic_pressure_pa"),
])
def test_the_campaign_columns_follow_the_table(breaks: dict[str, float], reason: str) -> None:
    good = {"deploy_tick": 100, "deploy_velocity_mps": 400.0, "deploy_altitude_m": 9e3,
            "deploy_mach": 1.5, "deploy_dynamic_pressure_pa": 500.0,
            "deploy_heating_ratio_n3": 0.5, "deploy_heating_ratio_n3_5": 0.4,
            "deploy_reason": 1}
    row = {f: 0.0 for f in FlightOutcome._fields} | good | breaks
    outcome = np.array([[row[f] for f in FlightOutcome._fields]], dtype=float)
    cols = result_columns(np.array([0]), {}, outcome, np.array([100.0]), [_box()], [""])
    assert cols["failure_reason"] == [reason] and not cols["success"][0]
    assert cols["deploy_reason"] == ["ratio"]  # the failure does not overwrite it
    failed = [lim.failure_reason(3.0) for lim in QUALIFICATION_TABLE
              if not cols[lim.verdict_column][0]]
    # the verdict columns and the failure reason are one count of one box
    assert failed[0] == reason and len(failed) == len(breaks)


def test_a_runs_figure_draws_every_limit_on_its_panel() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sim.closedloop.figures import run_figure

    r = run(load_scenario("nominal"), history=True)
    assert r.deployed
    fig = run_figure(r)
    try:
        texts = " | ".join(t.get_text() for a in fig.axes if a.get_legend() is not None
                           for t in a.get_legend().get_texts())
    finally:
        plt.close(fig)
    # the panels show altitude, Mach and q: each of their limits is a line (the altitude
    # floor's was keyed by a name the verdicts never carried, and was never drawn)
    for lim in QUALIFICATION_TABLE:
        if lim.quantity in ("altitude_m", "mach", "dynamic_pressure_pa"):
            assert lim.label in texts, lim.label

"""Variance shares on a synthetic campaign whose answer is known."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.campaign.sensitivity import sensitivity, shares


def synthetic(n: int = 4000, seed: int = 3) -> tuple[dict[str, np.ndarray], np.ndarray]:
    rng = np.random.default_rng(seed)
    x1 = rng.normal(0.0, 2.0, n)          # 3 x1: variance 36
    x2 = rng.uniform(-1.0, 1.0, n)        # 4 x2: variance 16/3
    atm = rng.choice(np.array(["G", "H", "I", "J"], dtype=object), n)
    offsets = {"G": -2.0, "H": 0.0, "I": 0.0, "J": 2.0}  # variance 2
    noise = rng.normal(0.0, 1.0, n)       # variance 1
    junk = rng.normal(0.0, 5.0, n)        # not in y
    y = 3.0 * x1 + 4.0 * x2 + np.array([offsets[a] for a in atm]) + noise
    return {"x1": x1, "x2": x2, "atmosphere": atm, "junk": junk}, y


def test_shares_recover_the_known_variance_fractions() -> None:
    inputs, y = synthetic()
    total = 36.0 + 16.0 / 3.0 + 2.0 + 1.0
    s, r2 = shares(inputs, y)
    assert s["x1"] == pytest.approx(36.0 / total, abs=0.02)
    assert s["x2"] == pytest.approx((16.0 / 3.0) / total, abs=0.01)
    assert s["atmosphere"] == pytest.approx(2.0 / total, abs=0.01)
    assert s["junk"] == pytest.approx(0.0, abs=0.003)
    assert r2 == pytest.approx(1.0 - 1.0 / total, abs=0.01)


def test_ranking_and_intervals_cover_the_truth() -> None:
    inputs, y = synthetic(2000, seed=11)
    total = 36.0 + 16.0 / 3.0 + 2.0 + 1.0
    res = sensitivity(inputs, {"deploy_velocity_mps": y}, resamples=100)
    ranking = res["outputs"]["deploy_velocity_mps"]["ranking"]
    assert [e["input"] for e in ranking][:3] == ["x1", "x2", "atmosphere"]
    truth = {"x1": 36.0 / total, "x2": (16.0 / 3.0) / total, "atmosphere": 2.0 / total}
    for e in ranking:
        if e["input"] in truth:
            lo, hi = e["interval_95"]
            assert lo <= truth[e["input"]] <= hi, e
    # reproducible: the bootstrap is seeded
    again = sensitivity(inputs, {"deploy_velocity_mps": y}, resamples=100)
    assert again == res


def test_runs_that_did_not_deploy_are_left_out() -> None:
    inputs, y = synthetic(500)
    y = y.copy()
    y[:100] = np.nan
    res = sensitivity(inputs, {"deploy_mach": y}, resamples=20)
    assert res["outputs"]["deploy_mach"]["runs"] == 400


def test_a_resample_with_one_level_of_a_choice_is_handled() -> None:
    # a bootstrap resample of a small campaign can hold one atmosphere only
    inputs, y = synthetic(60, seed=5)
    inputs["atmosphere"] = np.array(["G"] * 59 + ["H"], dtype=object)
    res = sensitivity(inputs, {"deploy_mach": y}, resamples=50)
    names = [e["input"] for e in res["outputs"]["deploy_mach"]["ranking"]]
    assert "x1" in names and "atmosphere" in names
    s, _ = shares({"atmosphere": np.array(["G"] * 10, dtype=object),
                   "x1": inputs["x1"][:10]}, y[:10])
    assert "atmosphere" not in s


def test_the_plot_takes_an_interval_that_misses_its_point(tmp_path: Path) -> None:
    # shares are clipped at 0 and biased, so a bootstrap interval can lie wholly above
    # the point estimate; the plot must still draw it
    from sim.campaign.sensitivity import plot_sensitivity

    res = {"outputs": {"deploy_mach": {"r2": 0.4, "runs": 40, "ranking": [
        {"input": "a", "share": 0.01, "interval_95": [0.02, 0.2]},
        {"input": "b", "share": 0.3, "interval_95": [0.2, 0.4]}]}}}
    png = tmp_path / "s.png"
    plot_sensitivity(res, png, "test")
    assert png.stat().st_size > 1000


def refitted(inputs: dict[str, np.ndarray], y: np.ndarray) -> tuple[dict[str, float], float]:
    """The oracle: R^2 of the full fit minus R^2 of the fit without each input, every fit a
    least-squares solve of its own (what each bootstrap resample did before issue 27)."""
    def r2(cols: list[np.ndarray]) -> float:
        a = np.column_stack([np.ones(len(y)), *cols])
        coef, *_ = np.linalg.lstsq(a, y, rcond=None)
        return 1.0 - float(np.sum((y - a @ coef) ** 2)) / float(np.sum((y - y.mean()) ** 2))

    def columns(name: str) -> list[np.ndarray]:
        x = inputs[name]
        if x.dtype == object:
            return [(x == v).astype(float) for v in sorted(set(x.tolist()))[1:]]
        return [x.astype(float)]

    full = r2([c for k in inputs for c in columns(k)])
    return {j: max(0.0, full - r2([c for k in inputs if k != j for c in columns(k)]))
            for j in inputs}, full


@settings(max_examples=60, deadline=None)
@given(n=st.integers(30, 400), p=st.integers(1, 8), seed=st.integers(0, 2**32 - 1),
       levels=st.integers(0, 4), offset=st.floats(-1e4, 1e4), spread=st.floats(1e-3, 1e3))
def test_shares_from_one_factorisation_equal_a_fit_per_input(n, p, seed, levels, offset,
                                                             spread) -> None:
    """The extra sum of squares read from one factorisation is each refit's drop in R^2,
    within 1e-9, whatever the inputs' offsets and scales (standardised first)."""
    rng = np.random.default_rng(seed)
    inputs = {f"x{i}": offset + spread * rng.normal(size=n) for i in range(p)}
    if levels >= 2:
        inputs["choice"] = rng.choice(np.array([f"L{i}" for i in range(levels)], dtype=object),
                                      n)
    y = rng.normal(size=n) + sum(rng.normal() * (v - offset) / spread
                                 for k, v in inputs.items() if k != "choice")
    got, r2 = shares(inputs, y)
    want, r2_want = refitted(inputs, y)
    if "choice" in inputs and len(set(inputs["choice"].tolist())) < 2:
        want.pop("choice")  # one level drawn: no column, no share
    assert r2 == pytest.approx(r2_want, abs=1e-9)
    assert set(got) == set(want)
    for k in want:
        assert got[k] == pytest.approx(want[k], abs=1e-9), k


def test_collinear_inputs_are_refitted_not_inverted() -> None:
    """A resample of barely more runs than columns (repeated rows, collinear columns) has a
    singular cross-product: each reduced model is fitted again, as before."""
    rng = np.random.default_rng(5)
    n = 12
    base = rng.normal(size=n)
    inputs = {"a": base, "b": 2.0 * base + 1.0, "c": rng.normal(size=n)}
    y = base + rng.normal(size=n)
    got, r2 = shares(inputs, y)
    want, r2_want = refitted(inputs, y)
    assert r2 == pytest.approx(r2_want, abs=1e-9)
    for k in want:
        assert got[k] == pytest.approx(want[k], abs=1e-9), k
    assert got["a"] == pytest.approx(0.0, abs=1e-9)  # b says the same: a explains nothing more


def test_the_bootstrap_gives_the_refits_shares_and_intervals_within_1e9() -> None:
    """Same seed, same resamples: the factored bootstrap's every share and interval end is
    the per-input refits' (what summaries printed before issue 27) within 1e-9."""
    inputs, y = synthetic(600, seed=21)
    outputs = {"deploy_velocity_mps": y, "deploy_mach": np.where(y > 8.0, np.nan, -0.5 * y)}
    fast = sensitivity(inputs, outputs, resamples=40)
    ref = sensitivity(inputs, outputs, resamples=40, method="refitted")
    for name, want in ref["outputs"].items():
        got = fast["outputs"][name]
        assert got["runs"] == want["runs"]
        assert got["r2"] == pytest.approx(want["r2"], abs=1e-9)
        assert [e["input"] for e in got["ranking"]] == [e["input"] for e in want["ranking"]]
        for g, w in zip(got["ranking"], want["ranking"], strict=True):
            assert g["share"] == pytest.approx(w["share"], abs=1e-9)
            assert g["interval_95"] == pytest.approx(w["interval_95"], abs=1e-9)
    with pytest.raises(ValueError, match="unknown method"):
        shares(inputs, y, method="exact")

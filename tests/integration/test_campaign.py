"""Monte Carlo campaigns: kernel == chute run, determinism, resume, Dask, bad input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from chute.cli import main
from sim.campaign.results import SCHEMA_VERSION, CampaignIOError, summarise, wilson_interval
from sim.campaign.runner import compute_chunk, result_row, run_campaign, run_only
from sim.campaign.spec import load_campaign, run_inputs, run_scenario
from sim.closedloop.flight import run
from sim.config import ConfigError

SMALL = """
description = "test campaign"
scenario = "{scenario}"
runs = {runs}
seed = 77
chunk_size = {chunk}

[run]
stop_after_deploy_s = 0.0

[dispersions]
entry_flight_path_angle_deg = {{ distribution = "uniform", low = -65.0, high = -55.0 }}
entry_velocity_fps = {{ distribution = "normal", mean = 25000.0, std = 50.0 }}
m_over_cda_kg_m2 = {{distribution = "truncated_normal", mean = 103, std = 5, low = 95, high = 111 }}
atmosphere = {{ distribution = "choice", values = ["G", "H", "I", "J"], weights = [1, 1, 1, 2] }}
density_scale = {{ distribution = "uniform", low = 0.9, high = 1.1 }}
accel_bias_mps2 = {{ distribution = "normal", mean = 0.0, std = 0.3 }}
accel_noise_density_mps2_rthz = {{ distribution = "uniform", low = 0.05, high = 0.5 }}
aoa_amplitude_deg = {{ distribution = "uniform", low = 0.0, high = 20.0 }}
aoa_frequency_hz = 1.5
"fsw.deploy_ratio" = {{ distribution = "uniform", low = 0.11, high = 0.13 }}
"""


def write_campaign(tmp_path: Path, name: str = "small", scenario: str = "nominal",
                   runs: int = 12, chunk: int = 5, extra: str = "") -> Path:
    p = tmp_path / f"{name}.toml"
    p.write_text(SMALL.format(scenario=scenario, runs=runs, chunk=chunk) + extra)
    return p


def same_row(a: dict, b: dict) -> bool:
    if a.keys() != b.keys():
        return False
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y):
            continue
        if x != y or type(x) is not type(y):
            return False
    return True


def same_table(a, b) -> bool:
    """Schema and every value equal (NaN equals NaN; chunk layout ignored)."""
    ra, rb = a.to_pylist(), b.to_pylist()
    return a.schema == b.schema and len(ra) == len(rb) and all(
        same_row(x, y) for x, y in zip(ra, rb, strict=True))


def assert_report_is_row(r, row: dict) -> None:
    """A ``chute run`` report (RunResult) against the campaign row of the same flight."""
    assert row["deployed"] == r.deployed and row["deploy_reason"] == r.deploy_reason
    for key in ("deploy_time_s", "deploy_velocity_mps", "deploy_altitude_m", "deploy_mach",
                "deploy_dynamic_pressure_pa", "true_peak_decel_mps2", "end_time_s"):
        mine = getattr(r, key)
        assert (mine is None and math.isnan(row[key])) or mine == row[key], key
    assert row["peak_decel_mps2"] == r.peak_decel_mps2 or r.peak_decel_mps2 is None
    assert row["end_reason"] == r.end_reason
    assert row["fault_flags"] == ",".join(r.faults)
    assert row["success"] == r.passed
    named = {v["name"]: v["passed"] for v in r.verdicts}
    heat = r.deploy_heating_ratio or {}
    for c in ("n3", "n3_5"):
        value = heat.get(c.replace("_", "."))
        assert (value is None and math.isnan(row[f"deploy_heating_ratio_{c}"])) or (
            row[f"deploy_heating_ratio_{c}"] == value)
    from sim.closedloop.scenario import QUALIFICATION_TABLE
    if r.deployed:
        n = 3.5 if "heating_ratio_n3.5" in named else 3.0
        for lim in QUALIFICATION_TABLE:
            assert row[lim.verdict_column] == named[lim.verdict_name(n)], lim.name


@pytest.mark.parametrize("scenario", ["nominal", "F5", "F6", "F2"])
def test_kernel_rows_equal_chute_run_field_by_field(tmp_path: Path, scenario: str) -> None:
    # F5 spikes and F2 saturation are timed from the true peak; F6 is the noisy sensor
    spec = load_campaign(write_campaign(tmp_path, scenario=scenario, runs=4, chunk=4))
    table, _ = compute_chunk(spec, 0, 4)
    rows = table.to_pylist()
    for i in range(4):
        inputs = run_inputs(spec, i)
        sc = run_scenario(spec, i, inputs)
        ref = run(sc)
        assert same_row(rows[i], result_row(i, inputs, ref, sc)), (scenario, i)
        assert rows[i]["run_index"] == i
        # the run's report and its row are built from one outcome by two functions:
        # they must say the same
        assert_report_is_row(ref, rows[i])
    # the runs really differ (dispersions drawn) and deploy
    assert len({r["deploy_tick"] for r in rows}) > 1
    assert all(r["deployed"] for r in rows)


def test_results_do_not_depend_on_chunks_or_workers(tmp_path: Path) -> None:
    a = run_campaign(load_campaign(write_campaign(tmp_path, "a", chunk=12)), tmp_path / "a",
                     workers=1)
    b = run_campaign(load_campaign(write_campaign(tmp_path, "b", chunk=5)), tmp_path / "b",
                     workers=2)
    ta = pq.read_table(a["results"])
    tb = pq.read_table(b["results"])
    assert same_table(ta, tb)
    assert ta.column("run_index").to_pylist() == list(range(12))
    only = run_only(load_campaign(write_campaign(tmp_path, "c")), 7)
    assert same_row(only, ta.to_pylist()[7])
    m = json.loads((tmp_path / "a" / "manifest.json").read_text())
    assert m["status"] == "complete" and m["root_seed"] == 77 and len(m["config_hash"]) == 64
    assert m["code_version"] and m["start_time"] and m["end_time"]
    assert m["schema_version"] == SCHEMA_VERSION


def test_interrupted_campaign_resumes_to_the_same_rows(tmp_path: Path) -> None:
    path = write_campaign(tmp_path, runs=15, chunk=4)
    full = run_campaign(load_campaign(path), tmp_path / "full")
    out = tmp_path / "cut"

    def stop_after_two(start: int, stop: int) -> None:
        if start == 4:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(load_campaign(path), out, on_chunk=stop_after_two)
    assert not (out / "results.parquet").exists()
    assert json.loads((out / "manifest.json").read_text())["status"] == "running"
    # a corrupt chunk (half written by a crash) must be recomputed, not trusted
    chunk0 = out / "chunks" / "chunk-000000000.parquet"
    chunk0.write_bytes(chunk0.read_bytes()[:100])
    with pytest.raises(CampaignIOError, match="pass --resume"):
        run_campaign(load_campaign(path), out)
    resumed = run_campaign(load_campaign(path), out, resume=True)
    # chunks 0 (corrupt), 8 and 12 (never written) are recomputed; chunk 4 is kept
    assert resumed["runs_computed"] == 4 + 4 + 3
    assert same_table(pq.read_table(resumed["results"]), pq.read_table(full["results"]))
    again = run_campaign(load_campaign(path), out, resume=True)
    assert again["runs_computed"] == 0
    assert not list((out / "chunks").glob(".*tmp*"))


def test_resuming_with_another_keep_history_is_refused(tmp_path: Path) -> None:
    """Kept histories change what the chunks hold: they are part of the results hash."""
    path = write_campaign(tmp_path, runs=4, chunk=4)
    out = tmp_path / "kept"
    first = run_campaign(load_campaign(path), out, keep_history=2)
    assert first["histories"] is not None
    for other in (0, 3):
        with pytest.raises(CampaignIOError, match="another campaign"):
            run_campaign(load_campaign(path), out, resume=True, keep_history=other)
    same = run_campaign(load_campaign(path), out, resume=True, keep_history=2)
    assert same["runs_computed"] == 0
    # no histories kept: the hash is the config hash, as before histories entered it
    spec = load_campaign(path)
    assert spec.results_hash(0) == spec.config_hash != spec.results_hash(2)


def test_another_campaigns_directory_is_refused(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    path = write_campaign(tmp_path, runs=3, chunk=3)
    out = tmp_path / "o"
    assert main(["campaign", str(path), "--out", str(out), "--json", "--quiet"]) == 0
    s = json.loads(capsys.readouterr().out)
    for key in ("runs", "runs_per_second", "compile_seconds", "success_probability",
                "percentiles", "results", "manifest"):
        assert key in s
    assert s["runs"] == 3 and s["runs_per_second"] > 0
    assert set(s["percentiles"]["deploy_velocity_mps"]) == {
        "p0.135", "p1", "p5", "p50", "p95", "p99", "p99.865"}
    before = (out / "results.parquet").read_bytes()
    assert main(["campaign", str(path), "--out", str(out), "--seed", "5", "--resume",
                 "--quiet"]) == 2
    assert "another campaign" in capsys.readouterr().err
    assert (out / "results.parquet").read_bytes() == before
    assert main(["campaign", "summary", str(out), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["success_probability"] == s["success_probability"]


def test_bad_campaign_names_every_problem(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    p = tmp_path / "bad.toml"
    p.write_text('scenario = "nominal"\nruns = 0\nseed = 1\nbogus = 3\n[dispersions]\n'
                 'entry_velocity = { distribution = "normal", mean = 1, std = 1 }\n'
                 'density_scale = { distribution = "uniform", low = 2.0, high = 1.0 }\n'
                 'accel_bias_mps2 = { distribution = "gamma" }\n'
                 '"fsw.no_such" = 1.0\n')
    out = tmp_path / "never"
    assert main(["campaign", str(p), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    for text in ("runs = 0", "bogus", "entry_velocity", "low < high", "gamma", "no_such"):
        assert text in err, text
    assert not out.exists()
    with pytest.raises(ConfigError, match=r"runs 0\.\.2"):
        run_only(load_campaign(write_campaign(tmp_path, runs=3)), 3)


def test_invalid_draws_are_recorded_as_failed_rows(tmp_path: Path) -> None:
    extra = '\n[sweep]\nentry_velocity_mps = { values = [7620.0, -5.0] }\n'
    text = SMALL.replace('entry_velocity_fps = {{ distribution = "normal", mean = 25000.0, '
                         'std = 50.0 }}\n', '')
    p = tmp_path / "sweep.toml"
    p.write_text(text.format(scenario="nominal", runs=4, chunk=4) + extra.replace(
        "[sweep]\n", "[sweep]\nrepeats = 2\n"))
    spec = load_campaign(p)
    assert spec.runs == 4
    table, _ = compute_chunk(spec, 0, 4)
    rows = table.to_pylist()
    assert [r["entry_velocity_mps"] for r in rows] == [7620.0, 7620.0, -5.0, -5.0]
    assert [r["success"] for r in rows[2:]] == [False, False]
    assert rows[2]["failure_reason"] == "invalid_input" and "entry_velocity" in rows[2]["error"]
    assert rows[0]["deployed"]
    # no trial of the trigger: counted apart, with the reason, and out of P(success)
    s = summarise(table)
    assert s["runs"] == 4 and s["runs_counted"] == 2
    assert s["invalid_draws"]["count"] == 2
    assert [d["run"] for d in s["invalid_draws"]["first"]] == [2, 3]
    assert list(s["invalid_draws"]["reasons"].values()) == [2]
    assert "entry_velocity" in next(iter(s["invalid_draws"]["reasons"]))
    assert "invalid_input" not in s["failures"]
    assert s["successes"] == sum(r["success"] for r in rows[:2])
    assert s["success_probability"] == s["successes"] / 2
    assert s["success_interval_95"] == list(wilson_interval(s["successes"], 2))
    # and the design's truth corridor keeps them apart instead of crashing
    from sim.campaign.design import fly_corridor

    corridor = fly_corridor(spec, threads=2)
    assert [d.run for d in corridor.invalid] == [2, 3] and len(corridor.runs) == 2
    assert corridor.invalid_summary()["count"] == 2


def test_sweep_grid_covers_every_point(tmp_path: Path) -> None:
    extra = ('\n[sweep]\natmosphere = { values = ["G", "J"] }\n'
             'entry_altitude_km = { start = 300.0, stop = 330.0, count = 3 }\n')
    text = SMALL.replace('atmosphere = {{ distribution = "choice", values = ["G", "H", "I", '
                         '"J"], weights = [1, 1, 1, 2] }}\n', '')
    p = tmp_path / "grid.toml"
    p.write_text(text.format(scenario="nominal", runs=6, chunk=6) + extra)
    spec = load_campaign(p)
    points = [(run_inputs(spec, i)["atmosphere"], run_inputs(spec, i)["entry_altitude_m"])
              for i in range(spec.runs)]
    assert points == [("G", 300e3), ("G", 315e3), ("G", 330e3),
                      ("J", 300e3), ("J", 315e3), ("J", 330e3)]


def test_wilson_interval_published_values() -> None:
    # Newcombe (1998), Stat. Med. 17, 857, Table I: 81/263 -> 0.2553-0.3662; 0/10 -> 0-0.2775
    lo, hi = wilson_interval(81, 263)
    assert (round(lo, 4), round(hi, 4)) == (0.2553, 0.3662)
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and round(hi, 4) == 0.2775


def test_dask_cluster_gives_the_same_rows(tmp_path: Path) -> None:
    from distributed import LocalCluster

    path = write_campaign(tmp_path, runs=10, chunk=3)
    local = run_campaign(load_campaign(path), tmp_path / "local")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp://",
                      dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://")
        dist = run_campaign(load_campaign(path), tmp_path / "dask",
                            scheduler=cluster.scheduler_address)
    assert same_table(pq.read_table(dist["results"]), pq.read_table(local["results"]))


def test_keep_history_stores_the_first_runs_only(tmp_path: Path) -> None:
    import numpy as np

    path = write_campaign(tmp_path, runs=5, chunk=2)
    spec = load_campaign(path)
    s = run_campaign(spec, tmp_path / "h", keep_history=3)
    h = pq.read_table(s["histories"])
    assert sorted(set(h.column("run_index").to_pylist())) == [0, 1, 2]
    ref = run(run_scenario(spec, 2), history=True).history
    rows = [r for r in h.to_pylist() if r["run_index"] == 2]
    assert len(rows) == len(ref["time_s"])
    for name in ("velocity_mps", "altitude_m", "reading_mps2", "peak_mps2", "mode"):
        assert np.array_equal(np.array([r[name] for r in rows]), ref[name]), name


def test_full_disk_leaves_no_half_file_and_resumes(tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    import errno

    import pyarrow.parquet as real_pq

    path = write_campaign(tmp_path, runs=6, chunk=3)
    full = run_campaign(load_campaign(path), tmp_path / "full")
    original = real_pq.write_table
    calls = {"n": 0}

    def disk_full_on_second(table, where, *a, **k):
        calls["n"] += 1
        if calls["n"] == 2:
            Path(where).write_bytes(b"PAR1 half a file")
            raise OSError(errno.ENOSPC, "No space left on device")
        return original(table, where, *a, **k)

    monkeypatch.setattr(real_pq, "write_table", disk_full_on_second)
    out = tmp_path / "disk"
    with pytest.raises(CampaignIOError, match="No space left"):
        run_campaign(load_campaign(path), out)
    monkeypatch.setattr(real_pq, "write_table", original)
    names = sorted(p.name for p in (out / "chunks").iterdir())
    assert names == ["chunk-000000000.json", "chunk-000000000.parquet"]  # nothing half-written
    resumed = run_campaign(load_campaign(path), out, resume=True)
    assert resumed["runs_computed"] == 3
    assert same_table(pq.read_table(resumed["results"]), pq.read_table(full["results"]))


PERTURBED = ('\ndensity_perturbation = { distribution = "gaussian_process", '
             "correlation_length_km = 8.0, sigma_table_km = [[0, 0.05], [340, 0.15]] }\n")


def test_density_perturbation_in_the_kernel_is_chunk_and_worker_independent(
        tmp_path: Path) -> None:
    # the kernel reads each run's drawn profile: rows equal chute run of the same scenario,
    # and do not depend on the chunking or the workers
    a = run_campaign(load_campaign(write_campaign(tmp_path, "pa", chunk=12, extra=PERTURBED)),
                     tmp_path / "pa", workers=1)
    b = run_campaign(load_campaign(write_campaign(tmp_path, "pb", chunk=5, extra=PERTURBED)),
                     tmp_path / "pb", workers=2)
    ta, tb = pq.read_table(a["results"]), pq.read_table(b["results"])
    assert same_table(ta, tb)
    spec = load_campaign(write_campaign(tmp_path, "pc", extra=PERTURBED))
    deltas = ta.column("density_perturbation").to_pylist()
    assert len(set(deltas)) == 12 and all(abs(d) < 0.5 for d in deltas)
    for i in (0, 7):
        res = run(run_scenario(spec, i), compiled=False)
        row = ta.to_pylist()[i]
        assert res.deploy_velocity_mps == row["deploy_velocity_mps"]
    # without the perturbation the same runs fly differently
    plain = compute_chunk(load_campaign(write_campaign(tmp_path, "pd")), 0, 12)[0]
    assert plain.column("deploy_velocity_mps").to_pylist() != ta.column(
        "deploy_velocity_mps").to_pylist()


def test_summary_sensitivity_ranks_the_dispersed_inputs(tmp_path: Path,
                                                        capfd: pytest.CaptureFixture[str]
                                                        ) -> None:
    out = tmp_path / "s"
    run_campaign(load_campaign(write_campaign(tmp_path, "s", runs=40, chunk=20)), out)
    assert main(["campaign", "summary", str(out), "--sensitivity", "--json", "--plots",
                 str(tmp_path / "plots")]) == 0
    s = json.loads(capfd.readouterr().out)["sensitivity"]
    assert "semi-partial" in s["estimator"]
    v = s["outputs"]["deploy_velocity_mps"]
    names = [e["input"] for e in v["ranking"]]
    # the entry speed and the deploy ratio drive the deploy velocity; the constant
    # aoa_frequency_hz is not an input
    assert set(names[:3]) & {"entry_velocity_mps", "fsw_deploy_ratio",
                             "entry_flight_path_angle_deg", "atmosphere"}
    assert "aoa_frequency_hz" not in names
    for e in v["ranking"]:
        lo, hi = e["interval_95"]
        assert 0.0 <= lo <= hi <= 1.0
    assert (tmp_path / "plots" / "sensitivity.png").is_file()
    assert main(["campaign", "summary", str(out), "--sensitivity"]) == 0
    assert "sensitivity (semi-partial" in capfd.readouterr().out

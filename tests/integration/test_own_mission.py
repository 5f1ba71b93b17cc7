"""Issue 17: a new user's own vehicle and mission. Vehicle inputs by mass and diameter,
command-line overrides, the preflight check, time histories and exports, summaries,
figures with complete legends and units, the configs reference and Table 1 as printed
(each test fails on the code before the issue)."""

from __future__ import annotations

import csv
import json
import math
import re
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from chute.cli import main
from chute.configs_doc import configs_markdown
from sim.campaign.plots import deploy_box_figure, deploy_times_figure, histogram_figure
from sim.campaign.preflight import preflight
from sim.campaign.results import summarise
from sim.campaign.spec import load_campaign, run_inputs
from sim.closedloop.figures import HISTORY_EXPORT, run_figure
from sim.closedloop.flight import run as fly
from sim.closedloop.scenario import load_scenario, parse_settings
from sim.config import ConfigError
from sim.physics.vehicle import load_vehicle

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "own_mission"


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = int(exc.code)  # type: ignore[arg-type]
    out, err = capsys.readouterr()
    return code, out, err


def vehicle_file(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "v.toml"
    p.write_text(text)
    return p


# ------------------------------------------------------------------ vehicle inputs

def test_mass_and_diameter_give_m_over_a(tmp_path: Path) -> None:
    v = load_vehicle(vehicle_file(tmp_path, "mass_kg = 850\ndiameter_m = 3.0\n"
                                  "cd_mach_table = [[0, 1.0], [40, 1.6]]\n"))
    assert v.mass_over_area_kg_m2 == pytest.approx(850 / (math.pi * 1.5**2), rel=1e-15)
    area = load_vehicle(vehicle_file(tmp_path, "mass_kg = 850\nreference_area_m2 = 7.0\n"
                                     "drag_coefficient = 1.7\n"))
    assert area.constant_cd and area.mass_over_area_kg_m2 == pytest.approx(850 / (1.7 * 7.0))


def test_table_from_mach_half_needs_an_explicit_extension(tmp_path: Path) -> None:
    text = "mass_kg = 850\ndiameter_m = 3.0\ncd_mach_table = [[0.5, 1.0], [40, 1.6]]\n"
    with pytest.raises(ConfigError, match=r'starts at Mach 0.5.*cd_below_table = "hold"'):
        load_vehicle(vehicle_file(tmp_path, text))
    v = load_vehicle(vehicle_file(tmp_path, text + 'cd_below_table = "hold"\n'))
    assert v.cd_mach[0] == 0.0 and v.cd_values[0] == 1.0 and v.cd_values[1] == 1.0


@pytest.mark.parametrize(("text", "needle"), [
    ("mass_kg = 850\ncd_mach_table = [[0, 1.0]]\n", "exactly one of diameter"),
    ("mass_kg = 850\ndiameter_m = 3\nreference_area_m2 = 7\ncd_mach_table = [[0, 1]]\n",
     "exactly one of diameter"),
    ("diameter_m = 3.0\nm_over_cda_kg_m2 = 60\n", "goes with mass"),
    ("mass_kg = 850\ndiameter_m = 3.0\n", "needs cd_mach_table"),
    ("mass_kg = 850\ndiameter_m = 3\nm_over_cda_kg_m2 = 60\n", "not both"),
])
def test_bad_mass_inputs_named(tmp_path: Path, text: str, needle: str) -> None:
    with pytest.raises(ConfigError, match=needle):
        load_vehicle(vehicle_file(tmp_path, text))


def test_results_column_named_for_what_it_holds() -> None:
    table_vehicle = load_campaign(EXAMPLE / "corridor.toml", runs=2)
    inputs = run_inputs(table_vehicle, 0)
    assert "m_over_a_kg_m2" in inputs and "m_over_cda_kg_m2" not in inputs
    assert "m_over_cda_kg_m2" in run_inputs(load_campaign("kaplan-demo", runs=2), 0)


# ---------------------------------------------------------------------- overrides

def test_set_overrides_scenario_and_fsw_keys() -> None:
    o = parse_settings(["fsw.deploy_ratio=0.10", "qualification.max_mach=2.0",
                        "entry.altitude_km=125", "atmosphere=H"])
    s = load_scenario("nominal", overrides=o)
    assert s.fsw.deploy_ratio == 0.10 and s.qualification.max_mach == 2.0
    assert s.case.entry_altitude_m == 125e3 and s.case.atmosphere.name == "H"
    assert s.overrides == tuple(o.text)


def test_bad_settings_named_at_once(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "run", "--set", "fsw.deploy_ratio=2", "--set",
                       "qualification.max_mach=-1", "--set", "nonsense", "--set", "x.y.z=1")
    assert code == 2
    assert "expected KEY=VALUE" in err and "unknown key path 'x.y.z'" in err
    code, _, err = run(capsys, "run", "--set", "fsw.deploy_ratio=2", "--set",
                       "qualification.max_mach=-1", "--set", "entry.velocity_kph=3")
    assert code == 2
    assert "deploy_ratio" in err and "allowed (0, 1)" in err
    assert "max_mach" in err and "out of range" in err and "velocity_kph" in err


def test_run_records_overrides_vehicle_and_altitude(capsys: pytest.CaptureFixture[str]
                                                    ) -> None:
    _code, out, _ = run(capsys, "run", "--vehicle", "pathfinder_class", "--entry-altitude-ft",
                       "400000", "--set", "fsw.deploy_ratio=0.10", "--json")
    d = json.loads(out)
    assert d["vehicle"] == "pathfinder_class"
    assert d["entry_altitude_m"] == pytest.approx(400000 * 0.3048)
    assert "fsw.deploy_ratio=0.10" in d["overrides"]
    assert isinstance(d["warnings"], list)


def test_a_sweep_without_runs_takes_the_grid(tmp_path: Path) -> None:
    camp = tmp_path / "c.toml"
    camp.write_text('scenario = "nominal"\nseed = 1\n[sweep]\nrepeats = 3\n'
                    'entry_flight_path_angle_deg = { values = [-40.0, -60.0] }\n')
    assert load_campaign(camp).runs == 6
    camp.write_text('scenario = "nominal"\nseed = 1\n')
    with pytest.raises(ConfigError, match=r"runs: missing.*or a \[sweep\]"):
        load_campaign(camp)


# ---------------------------------------------------------------------- preflight

def test_preflight_names_the_misfits_of_a_shallow_entry() -> None:
    w = "\n".join(preflight(load_scenario(EXAMPLE / "mission.toml")).warnings)
    assert "backup_delay_s = 25 s expires" in w and "Mach 12" in w
    assert "expected_entry_velocity_mps = 7620" in w
    assert "outside the peak window" in w
    assert "outside the [qualification] box" in w


def test_preflight_quiet_where_the_parameters_fit() -> None:
    assert preflight(load_scenario("nominal")).warnings == ()
    assert preflight(load_scenario("pathfinder_class",
                                   fsw="pathfinder_class_designed")).warnings == ()


def test_preflight_min_peak_and_arm_timeout() -> None:
    s = load_scenario("nominal", overrides=parse_settings(
        ["fsw.min_peak_mps2=1100", "fsw.arm_timeout_s=10"]))
    w = "\n".join(preflight(s).warnings)
    assert "min_peak_mps2 = 1100" in w and "arm_timeout_s = 10 s expires" in w


def test_strict_turns_warnings_into_exit_2(capsys: pytest.CaptureFixture[str],
                                          tmp_path: Path) -> None:
    plot = tmp_path / "p.png"
    code, out, err = run(capsys, "run", "--scenario", str(EXAMPLE / "mission.toml"),
                         "--strict", "--plot", str(plot))
    assert code == 2 and "preflight: backup_delay_s" in err and not plot.exists()
    code, out, err = run(capsys, "run", "--scenario", str(EXAMPLE / "mission.toml"), "--json")
    assert code == 1
    assert any("backup_delay_s" in w for w in json.loads(out)["warnings"])
    assert "chute: warning: backup_delay_s" in err


# --------------------------------------------------------------------- histories

@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_run_history_columns(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                             suffix: str) -> None:
    path = tmp_path / f"h{suffix}"
    code, _, _ = run(capsys, "run", "--history", str(path))
    assert code == 0
    t = pq.read_table(path) if suffix == ".parquet" else pa.table(
        {k: list(v) for k, v in zip(*_csv_columns(path), strict=True)})
    names = [c for c, *_ in HISTORY_EXPORT]
    assert t.column_names[:len(names)] == names
    r = fly(load_scenario("nominal"), history=True)
    v = np.asarray(t.column("velocity_mps").to_pylist(), dtype=float)
    assert np.array_equal(v, r.history["velocity_mps"])
    gamma = np.asarray(t.column("flight_path_angle_deg").to_pylist(), dtype=float)
    assert gamma[0] == pytest.approx(-60.0)
    mach = np.asarray(t.column("mach").to_pylist(), dtype=float)
    assert mach[0] > 20 and np.all(np.isfinite(mach))


def _csv_columns(path: Path) -> tuple[list[str], list[list[str]]]:
    with path.open() as fh:
        rows = list(csv.reader(fh))
    return rows[0], [list(col) for col in zip(*rows[1:], strict=True)]


def test_history_refuses_unknown_format(capsys: pytest.CaptureFixture[str],
                                        tmp_path: Path) -> None:
    code, _, err = run(capsys, "run", "--history", str(tmp_path / "h.txt"),
                       "--plot", str(tmp_path / "nodir" / "p.png"))
    assert code == 2 and "unknown table format" in err and "--plot" in err


@pytest.mark.slow
def test_sil_history_and_tlog_export(capsys: pytest.CaptureFixture[str],
                                     tmp_path: Path) -> None:
    hist, tlog, table = tmp_path / "s.parquet", tmp_path / "s.tlog", tmp_path / "m.csv"
    png = tmp_path / "sil.png"
    code, _, _ = run(capsys, "sil", "--history", str(hist), "--tlog", str(tlog),
                     "--plot", str(png))
    assert code == 0 and png.stat().st_size > 10_000
    t = pq.read_table(hist)
    ref = fly(load_scenario("nominal"), history=True)
    n = ref.history["time_s"].size
    assert t.num_rows == n
    # the flight software's side from the flight computer equals the in-process run's
    for col in ("filtered_mps2", "peak_mps2", "threshold_mps2"):
        assert np.array_equal(np.asarray(t.column(col).to_pylist(), dtype=float),
                              ref.history[col], equal_nan=True)
    code, out, _ = run(capsys, "tlog", "export", str(tlog), "--out", str(table), "--json")
    d = json.loads(out)
    assert code == 0 and d["rows"] > 3 * n
    names, cols = _csv_columns(table)
    kinds = dict(zip(names, cols, strict=True))["msg_type"]
    assert "HIL_SENSOR" in kinds and "HIL_ACTUATOR_CONTROLS" in kinds
    assert "HIL_SENSOR.xacc" in names and "STATUSTEXT.text" in names


# --------------------------------------------------------------------- summaries

def _results(n: int, mach: list[float], q: list[float], points: list[float]) -> pa.Table:
    ok_m = [m <= 2.0 for m in mach]
    ok_q = [x <= 800 for x in q]
    return pa.table({
        "run_index": list(range(n)), "error": [""] * n,
        "success": [a and b for a, b in zip(ok_m, ok_q, strict=True)],
        "deployed": [True] * n, "failure_reason": [
            "" if a and b else ("violates_mach" if not a else "violates_dynamic_pressure_pa")
            for a, b in zip(ok_m, ok_q, strict=True)],
        "deploy_reason": ["ratio"] * n, "atmosphere": ["H"] * n,
        "deploy_velocity_mps": [400.0] * n, "deploy_altitude_m": [10470.0] * n,
        "deploy_mach": mach, "deploy_dynamic_pressure_pa": q,
        "deploy_heating_ratio": [0.01] * n, "verdict_mach": ok_m,
        "verdict_dynamic_pressure": ok_q, "verdict_heating": [True] * n,
        "verdict_altitude": [True] * n, "verdict_min_dynamic_pressure": [True] * n,
        "fsw_deploy_ratio": points, "deploy_time_s": [90.0] * n,
        "true_peak_time_s": [50.0] * n})


def test_summary_counts_every_violation_and_each_sweep_point() -> None:
    t = _results(4, [2.5, 2.5, 1.5, 1.5], [900, 700, 700, 700], [0.1, 0.1, 0.05, 0.05])
    s = summarise(t, ["fsw_deploy_ratio"])
    assert s["violations"]["max_mach"] == 2 and s["violations"]["max_dynamic_pressure_pa"] == 1
    assert s["failures"] == {"violates_mach": 2}
    pts = s["per_sweep_point"]
    assert [p["point"] for p in pts] == [{"fsw_deploy_ratio": 0.1}, {"fsw_deploy_ratio": 0.05}]
    assert [p["successes"] for p in pts] == [0, 2]


def test_printed_summary_fixed_point_with_units(capsys: pytest.CaptureFixture[str]) -> None:
    from chute.cli import _print_campaign_summary  # the CLI's own printer, as it prints

    t = _results(2, [1.5, 1.6], [700, 700], [0.1, 0.05])
    s = summarise(t, ["fsw_deploy_ratio"])
    s["campaign"] = "x"
    _print_campaign_summary(s)
    out = capsys.readouterr().out
    assert "deploy altitude, m:" in out and "e+0" not in out and "10470" in out
    assert "fsw_deploy_ratio = 0.05" in out


# ----------------------------------------------------------------------- figures

UNIT = re.compile(r"(, \S+|\(dimensionless\)|\(-\)|^mode$|runs per bin)")


def assert_report_grade(fig: object) -> None:
    """Every axis label carries a unit; every drawn series is named in a legend."""
    for ax in fig.axes:  # type: ignore[attr-defined]
        if not ax.get_visible() or not ax.axison:
            continue
        for label in (ax.get_xlabel(), ax.get_ylabel()):
            if label:
                assert UNIT.search(label), f"axis label without a unit: {label!r}"
        legend = ax.get_legend()
        artists = (*ax.get_lines(), *ax.patches, *ax.collections)
        drawn = [a for a in artists if not a.get_label().startswith("_")]
        if drawn:
            assert legend is not None, f"{ax.get_ylabel()!r}: series drawn, no legend"
            names = {t.get_text() for t in legend.get_texts()}
            missing = {a.get_label() for a in drawn} - names
            assert not missing, missing
        # an unlabelled line is a further segment of a named series: same look
        looks = {_look(a) for a in ax.get_lines() if not a.get_label().startswith("_")}
        for a in ax.get_lines():
            if a.get_label().startswith("_") and len(a.get_xdata()) > 0:
                assert _look(a) in looks, f"series drawn without a legend entry: {a}"


def _look(a: object) -> tuple:
    import matplotlib.colors as mcolors

    get = getattr
    colour = get(a, "get_color", lambda: None)()
    return (mcolors.to_hex(colour) if isinstance(colour, str | tuple) else None,
            get(a, "get_linestyle", lambda: None)(), get(a, "get_marker", lambda: None)())


def test_run_figure_is_report_grade() -> None:
    r = fly(load_scenario("nominal"), history=True)
    fig = run_figure(r)
    assert_report_grade(fig)
    title = fig._suptitle.get_text()
    assert "paper_capsule" in title and "atmosphere J" in title and "-60.00 deg" in title
    # the y-scale follows the entry pulse, not the canopy's larger opening load
    shallow = fly(load_scenario(EXAMPLE / "mission.toml"), history=True)
    h = shallow.history
    pre = h["true_decel_mps2"][h["time_s"] <= shallow.deploy_time_s]
    assert h["true_decel_mps2"].max() > 2 * pre.max()
    fig = run_figure(shallow)
    assert fig.axes[0].get_ylim()[1] == pytest.approx(1.15 * pre.max())
    assert any("off scale" in t.get_text() for t in fig.axes[0].get_legend().get_texts())


def test_campaign_figures_are_report_grade() -> None:
    t = _results(4, [2.5, 2.5, 1.5, 1.5], [900, 700, 700, 700], [0.1, 0.1, 0.05, 0.05])
    base = load_scenario(EXAMPLE / "mission.toml")
    for fig in (histogram_figure(t, base, ["fsw_deploy_ratio"]),
                deploy_box_figure(t, base, ["fsw_deploy_ratio"]),
                deploy_times_figure(t, ["fsw_deploy_ratio"])):
        assert_report_grade(fig)
    box = deploy_box_figure(t, base, ["fsw_deploy_ratio"])
    names = {x.get_text() for x in box.axes[0].get_legend().get_texts()}
    assert any(n.startswith("Mach 2") for n in names)
    assert any("fsw_deploy_ratio = 0.05" in n for n in names)
    # these passing deploys (400 m/s at 10.47 km) are outside atmosphere H's undispersed
    # lines: no region is shaded as "inside", and the legend says why
    assert "inside every limit" not in names
    assert any(n.startswith("no region shaded") for n in names)


def test_the_deploy_box_shades_only_where_every_passing_deploy_is_and_marks_backups() -> None:
    from sim.campaign.plots import box_lines, inside_lines

    base = load_scenario(EXAMPLE / "mission.toml")
    qual = base.qualification
    h = np.linspace(1.0, 40e3, 200)
    lines = box_lines("H", qual, h)
    k = int(np.searchsorted(h, 10470.0))
    ceiling = min(lines["q"][k], lines["mach"][k], lines["heating"][k])
    inside_v = 0.5 * (ceiling + lines["q_floor"][k])
    assert inside_lines(lines, h, np.array([inside_v, 1.01 * ceiling]),
                        np.array([h[k], h[k]]), qual.min_altitude_m).tolist() == [True, False]
    t = _results(4, [1.5] * 4, [700] * 4, [0.1, 0.1, 0.05, 0.05])
    t = t.set_column(t.column_names.index("deploy_velocity_mps"), "deploy_velocity_mps",
                     pa.array([inside_v] * 4))
    t = t.set_column(t.column_names.index("deploy_altitude_m"), "deploy_altitude_m",
                     pa.array([float(h[k])] * 4))
    t = t.set_column(t.column_names.index("deploy_reason"), "deploy_reason",
                     pa.array(["ratio", "backup_timer", "ratio", "arm_timeout"]))
    names = {x.get_text() for x in
             deploy_box_figure(t, base, ["fsw_deploy_ratio"]).axes[0].get_legend().get_texts()}
    assert "inside every limit" in names
    assert "backup-timer deploys, fsw_deploy_ratio = 0.1 (1 runs)" in names
    assert "arm-timeout deploys, fsw_deploy_ratio = 0.05 (1 runs)" in names
    assert "deploys, fsw_deploy_ratio = 0.1 (1 runs)" in names
    hist = histogram_figure(t, base, ["fsw_deploy_ratio"])
    mach_ax = hist.axes[2]
    assert any(abs(line.get_xdata()[0] - 2.0) < 1e-12 for line in mach_ax.get_lines())


def test_paper_figures_are_report_grade() -> None:
    from sim.studies.paper import fig1_figure, fig2_figure

    fig1, fig2 = fig1_figure(), fig2_figure()
    for fig in (fig1, fig2):
        assert_report_grade(fig)
    # Fig 1's legend sits outside the axes, so no curve runs under it
    box = fig1.axes[0].get_legend().get_bbox_to_anchor()._bbox
    assert box.x0 > 1.0
    names = {t.get_text() for t in fig2.axes[0].get_legend().get_texts()}
    assert any("Kaplan G-J" in n for n in names)


def test_sensitivity_and_aoa_figures_are_report_grade() -> None:
    from types import SimpleNamespace

    from sim.campaign.sensitivity import sensitivity_figure
    from sim.studies.aoa_study import aoa_figure

    ranking = [{"input": f"x{i}", "share": 0.5 / (i + 1), "interval_95": [0.1, 0.6]}
               for i in range(3)]
    result = {"outputs": {"deploy_mach": {"r2": 0.9, "ranking": ranking},
                          "deploy_dynamic_pressure_pa": {"r2": None, "ranking": ranking}}}
    assert_report_grade(sensitivity_figure(result))
    t = np.linspace(0.0, 10.0, 50)
    runs = {a: SimpleNamespace(time_s=t, alpha_deg=a * np.sin(t), true_drag_mps2=t + 2.0,
                               reading_mps2=(t + 2.0) * 0.98) for a in (0.0, 20.0)}
    fig = aoa_figure(runs)
    assert_report_grade(fig)
    assert all(ax.get_legend() is not None for ax in fig.axes)


# ------------------------------------------------------------------ docs and paper

def test_configs_reference_matches_the_schemas() -> None:
    assert (ROOT / "docs" / "configs.md").read_text() == configs_markdown(), (
        "regenerate: chute configs --markdown > docs/configs.md")
    text = configs_markdown()
    for key in ("`mass_<unit>`", "`cd_below_table`", "`max_mach`", "`min_dynamic_pressure_<unit>`",
                "### [qualification]", "### [sweep]", "`truncated_normal`"):
        assert key in text


def test_table1_printed_beside_computed(capsys: pytest.CaptureFixture[str]) -> None:
    _code, out, _ = run(capsys, "paper", "table1", "--json")
    rows = {(r["atmosphere"], r["entry_angle_deg"]): r for r in json.loads(out)}
    assert rows[("J", -60.0)]["velocity_fps_printed"] == 2430
    assert rows[("G", -20.0)]["altitude_ft_printed"] == 81000
    assert all(r["velocity_fps_printed"] is not None for r in rows.values())


def test_the_product_cites_only_what_ships_in_the_repository() -> None:
    """Code, configs and docs cite docs/reference.md and the fault scenarios' table, never
    the design notes that do not ship (their names, or the path they live at)."""
    private = ("REFERENCE.md", "FAULTS.md", "FAULTS F", "ARCHITECTURE.md", "../shared",
               "design card", "hil.processes")
    files = [ROOT / "README.md", *ROOT.glob("docs/*.md"), *ROOT.glob("configs/**/*.toml")]
    for package in ("chute", "sim", "flightsw", "hil"):
        files += ROOT.glob(f"{package}/**/*.py")
    hits = []
    for p in files:
        for i, line in enumerate(p.read_text().splitlines(), 1):
            if any(name in line for name in private):
                hits.append(f"{p.relative_to(ROOT)}:{i}: {line.strip()}")
    assert not hits, hits
    assert (ROOT / "docs" / "reference.md").is_file()


@pytest.mark.slow
def test_readme_walkthrough_runs_as_written(tmp_path: Path) -> None:
    """The README's "your own vehicle and mission" commands, run from a checkout copy's
    root as a user would: each exits 0, or the code its ``# exit N`` comment states."""
    import os
    import shutil
    import subprocess
    import sys

    text = (ROOT / "README.md").read_text()
    block = text.split("<!-- walkthrough -->", 1)[1].split("<!-- /walkthrough -->", 1)[0]
    commands = [line for line in block.splitlines()
                if line.strip() and not line.startswith(("#", "```"))]
    assert len(commands) >= 9
    work = tmp_path / "clone"
    work.mkdir()
    shutil.copytree(ROOT / "examples", work / "examples")
    (work / ".venv").mkdir()
    (work / ".venv" / "bin").mkdir()
    chute = work / ".venv" / "bin" / "chute"
    # the checkout under test, whatever interpreter runs the tests
    chute.write_text(f"#!/bin/sh\nexec {sys.executable} -m chute \"$@\"\n")
    chute.chmod(0o755)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "CHUTE_CONFIGS": str(ROOT / "configs")}
    for line in commands:
        cmd, _, note = line.partition("  # exit ")
        want = int(note) if note else 0
        done = subprocess.run(["sh", "-c", cmd], cwd=work, env=env, capture_output=True,
                              text=True, timeout=1200)
        assert done.returncode == want, f"{cmd}\n{done.stderr[-2000:]}"
    for out in ("run.png", "run.csv", "sil.png", "sil.parquet", "sil_messages.csv",
                "plots/deploy_box.png", "designed.toml"):
        assert (work / "out" / "own" / out).is_file(), out

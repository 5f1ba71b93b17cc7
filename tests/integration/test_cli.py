"""The CLI through its public interface: outputs, JSON keys, exit codes, bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from chute.cli import main

REPO = Path(__file__).resolve().parents[2]


def run(capsys, *argv: str) -> tuple[int, str, str]:
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse usage errors
        code = int(exc.code)
    out, err = capsys.readouterr()
    return code, out, err


def test_table2_json(capsys) -> None:
    code, out, _ = run(capsys, "paper", "table2", "--json")
    assert code == 0
    rows = json.loads(out)
    assert [r["atmosphere"] for r in rows] == ["G", "H", "I", "J"]
    for r in rows:
        for key in ("beta_per_ft", "surface_density_slug_ft3",
                    "artificial_surface_density_slug_ft3"):
            assert {key, key + "_printed", key + "_rel_error"} <= set(r)
            assert r[key + "_rel_error"] == pytest.approx(r[key] / r[key + "_printed"] - 1)
    assert rows[3]["artificial_surface_density_slug_ft3_printed"] == 27.55e-5


@pytest.mark.slow
def test_table1_json(capsys) -> None:
    code, out, _ = run(capsys, "paper", "table1", "--json")
    assert code == 0
    rows = json.loads(out)
    assert [(r["atmosphere"], r["entry_angle_deg"]) for r in rows] == [
        ("G", -90), ("G", -40), ("G", -20), ("H", -90), ("I", -90), ("J", -90), ("J", -60),
        ("J", -40)]
    keys = {"atmosphere", "entry_angle_deg", "velocity_fps", "altitude_ft",
            "velocity_fps_sampled", "altitude_ft_sampled", "peak_decel_g", "mach"}
    for r in rows:
        assert keys <= set(r)
        assert 1000 < r["velocity_fps"] < 4000 and 20_000 < r["altitude_ft"] < 100_000
        assert r["velocity_fps_sampled"] <= r["velocity_fps"]


def test_table1_text(capsys) -> None:
    code, out, _ = run(capsys, "paper", "table1")
    assert code == 0
    assert "troposphere" in out and out.count("\n") >= 10


def test_eq7(capsys) -> None:
    code, out, _ = run(capsys, "paper", "eq7", "--ratio", "0.12", "--entry-velocity-fps",
                       "25000", "--json")
    assert code == 0
    d = json.loads(out)
    assert d["post_peak"] == pytest.approx(0.097340, abs=5e-7)
    assert d["pre_peak"] == pytest.approx(0.977148, abs=5e-7)
    assert d["post_peak_velocity_fps"] == pytest.approx(2433.51, abs=0.01)


@pytest.mark.parametrize("ratio", ["12", "0", "-0.1", "nan", "abc"])
def test_eq7_bad_ratio_exit_2(capsys, ratio: str) -> None:
    code, out, err = run(capsys, "paper", "eq7", "--ratio", ratio)
    assert code == 2 and out == ""
    assert "--ratio" in err
    if ratio == "12":
        assert "allowed (0, 1]" in err and "percentage" in err


@pytest.mark.parametrize("fig", ["fig1", "fig2"])
def test_figures_written(capsys, tmp_path: Path, fig: str) -> None:
    code, out, _ = run(capsys, "paper", fig, "--out", str(tmp_path / "figs"))
    assert code == 0
    png = Path(out.splitlines()[0])
    assert png.parent == tmp_path / "figs"
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    assert list(png.parent.iterdir()) == [png]  # no temporary left behind


def test_figure_out_is_a_file_exit_2(capsys, tmp_path: Path) -> None:
    f = tmp_path / "taken"
    f.write_text("x")
    code, _, err = run(capsys, "paper", "fig1", "--out", str(f))
    assert code == 2 and "not a directory" in err
    assert f.read_text() == "x"


def test_atmosphere_query(capsys) -> None:
    code, out, _ = run(capsys, "atmosphere", "us1962", "--altitude-ft", "120000", "--json")
    assert code == 0
    lvl = json.loads(out)["levels"][0]
    assert lvl["density_kg_m3"] == pytest.approx(6.6486e-3, rel=1e-3)


def test_atmosphere_bad_input(capsys) -> None:
    code, _, err = run(capsys, "atmosphere", "Q", "--altitude-m", "0")
    assert code == 2 and "unknown atmosphere 'Q'" in err and "us1962" in err
    code, _, err = run(capsys, "atmosphere", "J", "--altitude-m=-5,10,-7")
    assert code == 2 and err.count("below the surface") == 2


def test_trajectory_json(capsys) -> None:
    code, out, _ = run(capsys, "trajectory", "--atmosphere", "J", "--entry-angle-deg", "-60",
                       "--entry-velocity-fps", "25000", "--entry-altitude-ft", "1.089e6",
                       "--gravity", "constant", "--json")
    assert code == 0
    d = json.loads(out)
    assert d["crossing"]["velocity_fps"] == pytest.approx(2469.4, abs=0.5)
    assert d["crossing_sampled"]["tick"] > d["peak_sampled"]["tick"]


def test_trajectory_reports_every_bad_value(capsys) -> None:
    code, out, err = run(capsys, "trajectory", "--entry-angle-deg", "-95", "--ratio", "12",
                         "--entry-altitude-m", "-3")
    assert code == 2 and out == ""
    assert "--ratio = 12" in err
    assert "allowed [-90, 90] deg" in err and "below the surface" in err
    assert "3 problems" in err


def test_bad_config_names_every_key(capsys, config_copy: Path) -> None:
    p = config_copy / "atmospheres" / "G.toml"
    p.write_text(p.read_text().replace("surface_pressure_mb", "surface_presure_mb")
                 .replace("molecular_weight_kg_kmol = 42.6", "molecular_weight = 42.6"))
    code, out, err = run(capsys, "atmosphere", "G", "--altitude-m", "0")
    assert code == 2 and out == ""
    assert "unknown key 'surface_presure_mb'" in err
    assert "'molecular_weight' has no unit" in err


def test_usage_error_exit_2(capsys) -> None:
    code, _, err = run(capsys, "paper", "table3")
    assert code == 2 and "invalid choice" in err


def test_console_script_runs_the_tree_under_test(tmp_path: Path) -> None:
    # the installed script imports whatever tree is installed; point it at the tree these
    # tests import (a clone, a mutated copy) and check that is the one it ran
    import chute

    tree = Path(chute.__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(tree), *filter(None, [os.environ.get("PYTHONPATH")])])}
    exe = Path(sys.executable).parent / "chute"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "chute"]
    res = subprocess.run([*cmd, "paper", "eq7", "--ratio", "0.12"], capture_output=True,
                         text=True, cwd=tmp_path, env=env, check=False)
    assert res.returncode == 0 and "0.097340" in res.stdout
    where = subprocess.run([sys.executable, "-c", "import chute; print(chute.__file__)"],
                           capture_output=True, text=True, cwd=tmp_path, env=env, check=True)
    assert Path(where.stdout.strip()).resolve() == Path(chute.__file__).resolve()


def test_fig2_json_lists_each_atmosphere(capsys, tmp_path: Path) -> None:
    code, out, _ = run(capsys, "paper", "fig2", "--out", str(tmp_path), "--json")
    assert code == 0
    rows = {r["atmosphere"]: r for r in json.loads(out)["max_deployment_velocity"]}
    assert set(rows) == {"G", "H", "I", "J"}
    # the steepest density gradient (G) allows the lowest deployment velocity
    assert min(rows, key=lambda a: rows[a]["max_deployment_velocity_fps_n3"]) == "G"
    assert rows["G"]["max_deployment_velocity_fps_n3"] == pytest.approx(3446.0, abs=1.0)


def test_unwritable_out_exit_2(capsys) -> None:
    code, out, err = run(capsys, "paper", "fig1", "--out", "/proc/no/such/dir")
    assert code == 2 and out == "" and "cannot write" in err

"""Campaigns over the rotating planet: the compiled kernel flies ``[entry] model =
"rotating"`` (sim.campaign.kernel.KERNELS), row for row what ``chute run`` flies.

The corridor is the Pathfinder-class entry as Braun and Manning give it (inertial),
with a wind profile, so the kernel's rows carry the rotation's and the wind's terms;
the planar reading of the same campaign differs by seconds in the deploy, which the
rows must show.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from chute.cli import main
from sim.campaign.runner import compute_chunk, result_row, run_campaign
from sim.campaign.spec import load_campaign, run_inputs, run_scenario
from sim.closedloop.flight import run

SCENARIO = """
base = "pathfinder_class"
fsw = "pathfinder_class_designed"

[entry]
model = "{model}"

[wind]
table_km = [[0.0, 12.0, -6.0], [40.0, 45.0, 20.0], [90.0, -30.0, 10.0], [130.0, 0.0, 0.0]]
"""

CAMPAIGN = """
description = "rotating-planet test corridor"
scenario = "{scenario}"
runs = 6
seed = 4242
chunk_size = {chunk}

[run]
stop_after_deploy_s = 0.0

[dispersions]
entry_flight_path_angle_deg = {{ distribution = "normal", mean = -14.06, std = 0.1 }}
entry_velocity_mps = {{ distribution = "normal", mean = 7260.0, std = 5.0 }}
density_scale = {{ distribution = "uniform", low = 0.95, high = 1.05 }}
accel_noise_density_ug_rthz = {{ distribution = "uniform", low = 50.0, high = 300.0 }}
aoa_amplitude_deg = {{ distribution = "uniform", low = 0.0, high = 5.0 }}
"fsw.deploy_ratio" = {{ distribution = "uniform", low = 0.045, high = 0.06 }}
"""


def write(tmp_path: Path, model: str = "rotating", chunk: int = 6, name: str = "c") -> Path:
    scen = tmp_path / f"scenario_{model}.toml"
    # planar: the same file without the wind, which the planar model refuses
    text = SCENARIO.format(model=model)
    scen.write_text(text if model == "rotating" else text.split("[wind]")[0])
    p = tmp_path / f"{name}.toml"
    p.write_text(CAMPAIGN.format(scenario=scen.as_posix(), chunk=chunk))
    return p


def same_row(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(
        (isinstance(a[k], float) and isinstance(b[k], float) and math.isnan(a[k])
         and math.isnan(b[k])) or (a[k] == b[k] and type(a[k]) is type(b[k])) for k in a)


@pytest.fixture(scope="module")
def rotating_rows(tmp_path_factory: pytest.TempPathFactory):
    spec = load_campaign(write(tmp_path_factory.mktemp("rot")))
    table, _ = compute_chunk(spec, 0, spec.runs)
    return spec, table.to_pylist()


def test_kernel_rows_over_the_rotating_planet_equal_chute_run(rotating_rows) -> None:
    spec, rows = rotating_rows
    assert spec.baseline.entry.model == "rotating" and len(spec.baseline.wind) == 4
    for i, row in enumerate(rows):
        inputs = run_inputs(spec, i)
        sc = run_scenario(spec, i, inputs)
        assert sc.entry.model == "rotating"
        assert same_row(row, result_row(i, inputs, run(sc), sc)), i
    assert len({r["deploy_tick"] for r in rows}) == len(rows)  # the draws differ
    assert all(r["deployed"] for r in rows)


def test_the_kernel_does_not_fly_a_rotating_campaign_as_a_planar_one(
        rotating_rows, tmp_path: Path) -> None:
    _, rows = rotating_rows
    planar = load_campaign(write(tmp_path, "planar"))
    flat = compute_chunk(planar, 0, planar.runs)[0].to_pylist()
    # the same draws (same seed and dispersions), another model: the Coriolis term
    # steepens a west-south-west entry, so every deploy comes seconds earlier
    for r, p in zip(rows, flat, strict=True):
        assert r["entry_velocity_mps"] == p["entry_velocity_mps"]
        assert r["deploy_tick"] < p["deploy_tick"] - 100


def test_rows_do_not_depend_on_chunks_or_threads(rotating_rows, tmp_path: Path) -> None:
    _, rows = rotating_rows
    a = run_campaign(load_campaign(write(tmp_path, chunk=6, name="a")), tmp_path / "a",
                     workers=1)
    b = run_campaign(load_campaign(write(tmp_path, chunk=4, name="b")), tmp_path / "b",
                     workers=2)
    assert a["model"] == b["model"] == "rotating"
    ta = pq.read_table(a["results"]).to_pylist()
    tb = pq.read_table(b["results"]).to_pylist()
    assert all(same_row(x, y) and same_row(x, z)
               for x, y, z in zip(ta, tb, rows, strict=True))


def test_the_command_flies_it_and_says_so(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["campaign", str(write(tmp_path)), "--runs", "2", "--out",
                 str(tmp_path / "out"), "--json", "--quiet"])
    s = json.loads(capsys.readouterr().out)
    assert code in (0, 1) and s["model"] == "rotating" and s["runs"] == 2
    main(["campaign", "summary", str(tmp_path / "out")])
    assert "over the rotating planet" in capsys.readouterr().out


def test_the_design_refuses_a_rotating_corridor_and_writes_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "designed.toml"
    code = main(["fsw", "design", "--mission", str(write(tmp_path)), "--runs", "8",
                 "--preliminary", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert "fsw design (its truth corridor) flies the planar model" in err
    assert not out.exists()

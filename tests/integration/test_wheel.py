"""The package works installed from a wheel, with no checkout: the wheel built from
this tree, installed into a fresh venv with the locked dependencies, runs
``chute paper table2``, ``chute run``, ``chute cone`` and a small campaign from a
directory outside the repository, finding its configs inside the package."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def clean_tree(dest: Path) -> Path:
    """A copy of the sources without build leftovers (a stale *.egg-info/SOURCES.txt would
    put files in the wheel that the packaging rules alone would leave out)."""
    import shutil

    ignore = shutil.ignore_patterns(".git", ".venv", "*.egg-info", "build", "dist", "out",
                                    "__pycache__", ".pytest_cache", ".ruff_cache",
                                    ".hypothesis")
    return Path(shutil.copytree(REPO, dest / "src", ignore=ignore))


def sh(args: list[str], cwd: Path, env: dict[str, str], timeout: float = 900) -> str:
    r = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"{args}: exit {r.returncode}\n{r.stdout[-2000:]}\n{r.stderr[-4000:]}"
    return r.stdout


def test_wheel_holds_every_package_module_and_every_config(tmp_path: Path) -> None:
    import zipfile

    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    sh([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
        "-w", str(tmp_path), str(clean_tree(tmp_path))], tmp_path, env)
    (wheel,) = tmp_path.glob("chute-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    want = {str(p.relative_to(REPO)) for d in ("chute", "flightsw", "sim", "hil")
            for p in (REPO / d).rglob("*.py")}
    want |= {"sim/configs/" + str(p.relative_to(REPO / "configs"))
             for p in (REPO / "configs").rglob("*") if p.is_file()}
    # the trigger in C: built where the package runs, from the sources it ships
    want |= {str(p.relative_to(REPO)) for p in (REPO / "flightsw" / "c").glob("*.[ch]")}
    assert want - names == set()


@pytest.mark.slow
def test_wheel_installed_in_a_fresh_venv_runs_outside_the_repository(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "CHUTE_CONFIGS", "VIRTUAL_ENV")}
    dist = tmp_path / "dist"
    sh([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
        "-w", str(dist), str(clean_tree(tmp_path))], tmp_path, env)
    (wheel,) = dist.glob("chute-*.whl")
    venv = tmp_path / "venv"
    sh([sys.executable, "-m", "venv", str(venv)], tmp_path, env)
    py = venv / "bin" / "python"
    sh([str(py), "-m", "pip", "install", "-q", "--disable-pip-version-check", "-r",
        str(REPO / "requirements.lock")], tmp_path, env)
    sh([str(py), "-m", "pip", "install", "-q", "--disable-pip-version-check", "--no-deps",
        str(wheel)], tmp_path, env)
    work = tmp_path / "elsewhere"
    work.mkdir()
    chute = str(venv / "bin" / "chute")

    where = json.loads(sh([str(py), "-c", "import json, sim, sim.config as c; print(json.dumps("
                           "[sim.__file__, str(c.configs_dir())]))"], work, env))
    assert all(str(venv) in p for p in where), where  # the installed copy, not the checkout

    table2 = json.loads(sh([chute, "paper", "table2", "--json"], work, env))
    here = json.loads(sh([sys.executable, "-m", "chute", "paper", "table2", "--json"], REPO,
                         env))
    assert table2 == here
    run = json.loads(sh([chute, "run", "--json"], work, env))
    assert run["deployed"] and run["passed"]
    # the Python API from the installed copy: the same flight, its history a DataFrame
    api = json.loads(sh([str(py), "-c", "import json; from chute import api; "
                         "f = api.fly('nominal'); h = f.history.to_pandas(); "
                         "print(json.dumps([f.deploy_tick, len(h), api.__file__]))"], work, env))
    assert api[0] == run["deploy_tick"] and api[1] == run["counters"]["ticks"]
    assert str(venv) in api[2]
    # the C core from the installed copy's own sources, built into a fresh directory
    c_env = dict(env, CHUTE_C_DIR=str(tmp_path / "c-build"))
    run_c = json.loads(sh([chute, "run", "--fsw-core", "c", "--json"], work, c_env))
    assert run_c["fsw_core"] == "c" and run_c["deploy_tick"] == run["deploy_tick"]
    assert list((tmp_path / "c-build").glob("trigger-release-*.so"))
    cone = json.loads(sh([chute, "cone", "--json"], work, env))
    assert cone["results"]
    summary = json.loads(sh([chute, "campaign", "kaplan-demo", "--runs", "8", "--out",
                             str(work / "camp"), "--quiet", "--json"], work, env, timeout=1800))
    assert summary["runs"] == 8
    assert (work / "camp" / "results.parquet").is_file()

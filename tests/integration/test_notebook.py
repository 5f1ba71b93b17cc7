"""examples/notebook.ipynb, run top to bottom in a fresh kernel (nbclient, ipykernel), and
the README's Python walkthrough, run as written: a new user's notebook path works."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def test_the_notebook_is_committed_without_outputs() -> None:
    nb = json.loads((ROOT / "examples" / "notebook.ipynb").read_text())
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert code and all(not c["outputs"] and c["execution_count"] is None for c in code)


@pytest.mark.slow
def test_the_notebook_runs_top_to_bottom(tmp_path: Path) -> None:
    import nbformat
    from nbclient import NotebookClient

    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    path = tmp_path / "examples" / "notebook.ipynb"
    nb = nbformat.read(path, as_version=4)
    # a fresh kernel: ipykernel's own "python3" is this interpreter (the project's .venv)
    client = NotebookClient(nb, timeout=900, kernel_name="python3",
                            resources={"metadata": {"path": str(path.parent)}})
    client.execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    # the flight's figure drawn, the design written with its report, the campaign a frame
    assert any("image/png" in o.get("data", {}) for o in outputs)
    out = tmp_path / "out" / "notebook"
    assert (out / "designed.toml").is_file() and (out / "review" / "report.html").is_file()
    frame = [o for o in outputs if "text/html" in o.get("data", {})]
    assert frame and "deploy_mach" in frame[-1]["data"]["text/html"]


@pytest.mark.slow
def test_readme_python_walkthrough_runs_as_written(tmp_path: Path) -> None:
    """The README's "your own vehicle and mission" in Python, run from a checkout copy's
    root; its own asserts state what each step shows."""
    text = (ROOT / "README.md").read_text()
    block = text.split("<!-- python-walkthrough -->", 1)[1].split(
        "<!-- /python-walkthrough -->", 1)[0]
    code = block.split("```python", 1)[1].split("```", 1)[0]
    assert "api.design(" in code and "to_pandas()" in code
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    (tmp_path / "walk.py").write_text(code)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "CHUTE_CONFIGS": str(ROOT / "configs")}
    done = subprocess.run([sys.executable, "walk.py"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=1500)
    assert done.returncode == 0, done.stderr[-3000:]
    for name in ("designed.toml", "review/report.html", "run.png"):
        assert (tmp_path / "out" / "own-py" / name).is_file(), name

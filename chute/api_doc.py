"""docs/api.md, generated from :mod:`chute.api`'s docstrings (``python -m chute.api_doc``;
``tests/integration/test_api.py`` checks the file equals this output)."""

from __future__ import annotations

import inspect
import re
from typing import Any

from chute import api

INTRO = """# The Python API (`chute.api`)

Generated from the docstrings by `python -m chute.api_doc > docs/api.md`; a test
checks the file against them, so every public name is here with its arguments.

```python
from chute import api

flight = api.fly(api.load_scenario("nominal", seed=3))      # chute run --seed 3 --json
flight.result["deploy_reason"], flight.deploy_tick             # the JSON chute run prints
df = flight.history.to_pandas()                                # per-tick history, SI units

spec = api.load_campaign("kaplan-demo", runs=200)              # chute campaign ... --runs 200
result = api.campaign(spec, "out/campaigns/mine")              # .summary is its --json
result.results.to_pandas()                                     # one row per run
result.sensitivity()                                           # campaign summary --sensitivity

d = api.design("pathfinder-class", runs=1000)                  # chute fsw design --mission ...
d.parameters, d.rationale, d.verification
d.write("designed.toml"); d.write_report("review/")           # --out, --report
```

Each function returns what its command prints with `--json` (the command is a thin
layer over it; a test compares the two on the same inputs). `pandas` is an optional
extra (`pip install 'chute[pandas]'`); the lock file `make demo` and `make test`
install has it. Settings are `--set` keys as keyword arguments:
`**{"qualification.max_mach": 2.0}`, or `qualification__max_mach=2.0`. Errors are
`api.InputError` (a `ConfigError`) naming every problem at once by its Python argument.
Results are deterministic: the same inputs and seed give bit-identical results for any
`workers`.

In Jupyter: `examples/notebook.ipynb` (your own vehicle, one flight with a plot, a design
with its review report, a small campaign as a DataFrame; a test runs it top to bottom).
To open it in a Jupyter of your own, register the project's interpreter as a kernel
once: `.venv/bin/python -m ipykernel install --user --name chute`.

"""


#: a numpy docstring's section header ("Parameters" over a line of dashes)
_SECTION = re.compile(r"^(\w[\w ]*)\n-+$", re.MULTILINE)


def _entry(name: str, obj: Any) -> str:
    # a section's dashes would make a Markdown heading: the name in bold instead
    doc = _SECTION.sub(r"**\1**\n", inspect.getdoc(obj) or "")
    if inspect.isclass(obj):
        head = f"## `{name}` (class)\n\n"
        members = []
        for m, v in vars(obj).items():
            if m.startswith("_"):
                continue
            if isinstance(v, property | staticmethod | classmethod) or inspect.isfunction(v):
                target = v.fget if isinstance(v, property) else v
                sig = "" if isinstance(v, property) else str(inspect.signature(target))
                first = (inspect.getdoc(target) or "").split("\n\n")[0].replace("\n", " ")
                members.append(f"- `{m}{sig}`: {first}")
        return head + doc + "\n\n" + ("\n".join(members) + "\n\n" if members else "")
    sig = str(inspect.signature(obj))
    return f"## `{name}{sig}`\n\n{doc}\n\n"


def api_markdown() -> str:
    """The API reference page."""
    return INTRO + "".join(_entry(n, getattr(api, n)) for n in api.__all__)


if __name__ == "__main__":
    print(api_markdown(), end="")

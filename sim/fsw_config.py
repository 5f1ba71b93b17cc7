"""Flight-software parameter files (``configs/fsw/*.toml``) and their docs.

A file sets parameters by their table names (which carry the unit:
``onset_threshold_mps2``); anything not set takes the table default. The
table itself, with ranges, defaults and sources, is
:data:`flightsw.parameters.PARAMETERS`; ``docs/parameters.md`` is generated
from it by :func:`parameters_markdown` (a test keeps the two equal).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from flightsw.parameters import PARAMETERS, ParameterError, Params, build_params
from sim.config import ConfigError, configs_dir, load_toml


def available_fsw_configs() -> list[str]:
    """Names of the parameter files in ``configs/fsw``."""
    return sorted(p.stem for p in configs_dir("fsw").glob("*.toml"))


def resolve_fsw_path(name_or_path: str | Path) -> Path:
    """The file of a parameter set given by name or path."""
    text = str(name_or_path)
    if text.endswith(".toml") or os.sep in text:
        return Path(text)
    path = configs_dir("fsw") / f"{text}.toml"
    if not path.is_file():
        raise ConfigError(f"unknown fsw parameter set '{text}'; valid: "
                          + ", ".join(available_fsw_configs()))
    return path


def load_fsw_values(name_or_path: str | Path) -> dict[str, Any]:
    """The parameter values of a file (validated), ``{name: value}``."""
    path = resolve_fsw_path(name_or_path)
    raw = load_toml(path)
    raw.pop("description", None)
    check_fsw_values(raw, f"fsw parameters '{path.stem}' ({path})")
    return raw


def fsw_hash(values: dict[str, Any]) -> str:
    """sha256 (hex) of a parameter set's values, key-sorted JSON: what a campaign's
    manifest records, so results name the exact parameters they flew."""
    import hashlib
    import json

    return hashlib.sha256(json.dumps(values, sort_keys=True).encode()).hexdigest()


def check_fsw_values(values: dict[str, Any], context: str) -> Params:
    """Validate parameter values; :class:`ConfigError` names every problem."""
    try:
        return build_params(values)
    except ParameterError as exc:
        raise ConfigError([f"{context}: {p}" for p in exc.problems]) from None


def parameters_markdown() -> str:
    """``docs/parameters.md``: the parameter table as Markdown."""
    lines = [
        "# Flight-software parameters",
        "",
        "Generated from `flightsw/parameters.py` by `chute fsw params --markdown`; do not",
        "edit by hand (a test checks this file against the table). Parameter files in",
        "`configs/fsw/*.toml` set values by name; names carry their unit. Loading checks",
        "every key and reports every problem at once: unknown keys, types, ranges, and the",
        "cross-checks (onset threshold inside the valid range, minimum peak above the onset",
        "threshold, M <= N, persistence window at most 16 samples, window minimums below",
        "maximums). Durations are converted once to whole sample ticks, rounded up. Changes",
        "are refused once the trigger is armed.",
        "",
        "| # | id | name | unit | min | max | default | description | source |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for p in PARAMETERS:
        if p.kind == "choice":
            lo = hi = "-"
            rng = " / ".join(p.choices)
            desc = f"{p.description} ({rng})"
        else:
            lo = ("(" if p.open_minimum else "[") + f"{p.minimum:g}"
            hi = f"{p.maximum:g}" + (")" if p.open_maximum else "]")
            desc = p.description
        unit = "-" if p.unit == "1" else p.unit
        lines.append(f"| {p.number} | `{p.param_id}` | `{p.name}` | {unit} | {lo} | {hi} | "
                     f"{p.default} | {desc} | {p.source} |")
    lines.append("")
    return "\n".join(lines)

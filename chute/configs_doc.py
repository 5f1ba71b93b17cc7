"""``docs/configs.md``: every config file's keys, generated from the loaders' schemas.

``chute configs --markdown`` prints it; a test keeps the file equal to this output,
as ``docs/parameters.md`` is kept equal to the parameter table.
"""

from __future__ import annotations

from sim.config import Field
from sim.units import UNIT_FAMILIES


def _row(f: Field, prefix: str = "") -> str:
    # the ranges are the loader's own text (Field.range_text), in SI
    fam = f.family
    if fam in UNIT_FAMILIES and fam != "dimensionless":
        key = f"`{prefix}{f.name}_<unit>`"
        units = ", ".join(UNIT_FAMILIES[fam])
        si = next(k for k, v in UNIT_FAMILIES[fam].items() if v == 1.0)
        rng = f.range_text(1.0, si)
    else:
        key = f"`{prefix}{f.name}`"
        units = {"dimensionless": "-", "text": "text", "bool": "true/false",
                 "table": "[[x, y], ...]"}.get(fam, fam)
        if fam == "dimensionless":
            rng = f.range_text()
        elif fam == "text" and f.choices:
            rng = " / ".join(f"`{c!s}`" if c else "`\"\"`" for c in f.choices)
        elif fam == "table":
            rng = f"y in {f.range_text()}"
        else:
            rng = "-"
    if f.required:
        default = "**required**"
    elif f.default is None:
        default = "-"
    elif fam in UNIT_FAMILIES and fam != "dimensionless" and isinstance(f.default, float):
        default = f"{f.default:.6g} (SI)"
    else:
        default = f"`{f.default!r}`" if isinstance(f.default, str) else f"{f.default:.6g}" \
            if isinstance(f.default, float) else str(f.default)
    return f"| {key} | {units} | {rng} | {default} | {f.description or '-'} |"


_HEAD = ("| key | units | range | default | meaning |", "|---|---|---|---|---|")


def configs_markdown() -> str:
    """The configs reference as Markdown (``docs/configs.md``)."""
    from sim.campaign.spec import DISTRIBUTIONS, campaign_schema
    from sim.closedloop.scenario import SETTABLE_TOP, scenario_schema
    from sim.flown.data import flown_schema
    from sim.physics.atmosphere import atmosphere_schemas
    from sim.physics.planet import planet_schema
    from sim.physics.vehicle import vehicle_schema

    out = [
        "# Config files: every key",
        "",
        "Generated from the loaders' schemas by `chute configs --markdown`; do not edit by",
        "hand (a test checks this file against the code). Every physical key carries its",
        "unit in its name: `<name>_<unit>` with one of the units listed (`altitude_km`,",
        "`velocity_fps`); the range is in the SI unit. Loading reports every problem of a",
        "file at once (unknown or misspelled key, missing unit, wrong type, out of range).",
        "Flight-software parameter files (`configs/fsw/`) are in `docs/parameters.md`.",
        "",
        "Files are found by name in `configs/<kind>/NAME.toml` (or `$CHUTE_CONFIGS`), or by",
        "path (any argument ending in `.toml` or containing `/`).",
        "",
        "## Vehicles (`configs/vehicles/`)",
        "",
        "Give the drag one way: `m_over_cda_<unit>` (m/(C_D A), constant C_D);",
        "`mass_over_area_<unit>` (m/A) with `cd_mach_table`; or `mass_<unit>` with",
        "`diameter_<unit>` or `reference_area_<unit>` and either `cd_mach_table` or a",
        "constant `drag_coefficient` (m/A or m/(C_D A) derived). A `cd_mach_table` that",
        "starts above Mach 0 needs `cd_below_table = \"hold\"` (its first C_D kept below it);",
        "its top must reach the run's entry Mach. `aero_table` (with `aero_model = \"table\"`)",
        "is rows `[alpha_deg, C_A, C_N]` from alpha = 0.",
        "",
        *_HEAD,
        *(_row(f) for f in vehicle_schema()),
        "",
        "## Atmospheres (`configs/atmospheres/`)",
        "",
        "`kind` selects the model; each kind's keys follow (the first three are common).",
        "An optional `[printed]` table holds a source's printed values for comparison.",
        "",
    ]
    for kind, fields in atmosphere_schemas().items():
        out += [f"### kind = \"{kind}\"", "", *_HEAD, *(_row(f) for f in fields), ""]
    out += [
        "## Planets (`configs/planets/`)",
        "",
        "An atmosphere names its planet. The closed loop's 3-DOF flies over the sphere",
        "of `radius`, planar and not rotating, unless the scenario's `[entry] model` is",
        "`rotating` (`chute run`, campaigns): then, as `chute flown` does, over the",
        "rotating planet with `rotation_rate` and `j2`. `sim.physics.frames` converts an",
        "inertial entry",
        "state to the planet-relative one with `rotation_rate`. `mars.toml` is the 1965",
        "note's Mars (not rotating); `mars_mean.toml` carries Mars's IAU rotation and J2",
        "with their sources.",
        "",
        *_HEAD,
        *(_row(f) for f in planet_schema()),
        "",
    ]
    out += [
        "## Scenarios (`configs/scenarios/`)",
        "",
        "A scenario may start from another (`base = \"NAME\"`): tables merge key by key",
        "(a key in another unit replaces the base's), arrays of tables replace. Any key",
        "below can also be set on the command line of `chute run`, `chute sil`,",
        "`chute simulate` and `chute campaign` with `--set SECTION.KEY=VALUE`",
        f"(top level: {', '.join(f'`{k}`' for k in SETTABLE_TOP)}), and any",
        "flight-software parameter with `--set fsw.NAME=VALUE`; settings are checked",
        "like the file and recorded in the result and the manifest. One quantity set",
        "twice (two units of one key, or a named option such as `--entry-altitude-m`,",
        "`--fsw` or `--seed` beside a `--set` of its key) is refused, naming both. A path",
        "in a file (`base`, `vehicle`, `atmosphere`, `fsw`) is relative to that file; a",
        "path on the command line, to the working directory. Whole numbers (`seed`,",
        "`run`, `rk4_substeps`, `frame_drop_every`) are kept exact.",
        "",
    ]
    for table, fields in scenario_schema().items():
        title = {"": "Top level", "commands": "[[commands]] (each entry)",
                 "faults": "[[faults]] (each entry)"}.get(table, f"[{table}]")
        extra = {"imu": ["", "Each `[[imu.channels]]` entry (channel 0, 1, 2) takes the same "
                         "keys and overrides `[imu]` for that channel."],
                 "faults": ["", "`channels` is `\"all\"` or a list of channel numbers."]}.get(
                     table, [])
        out += [f"### {title}", "", *_HEAD, *(_row(f) for f in fields), *extra, ""]
    out += [
        "## Flown entries (`configs/flown/NAME/`)",
        "",
        "A vehicle that flew, for `chute flown NAME`: `flight.toml` (below) and the two",
        "CSV files it names. The acceleration record has columns `time_s`, `axial_mps2`",
        "(positive decelerating) and an optional `replaced` (0/1); the reconstruction",
        "`time_s`, `radius_km`, `density_kg_m3`, `pressure_pa`, `temperature_k`,",
        "`speed_mps`; both on the archive's clock (`[datum]`), `#` lines are comments.",
        "`chute run --accel-record` reads the same record format (CSV or Parquet).",
        "",
    ]
    for table, fields in flown_schema().items():
        out += [f"### {'Top level' if not table else f'[{table}]'}", "", *_HEAD,
                *(_row(f) for f in fields), ""]
    c = campaign_schema()
    out += [
        "## Campaigns (`configs/campaigns/`)",
        "",
        "| key | meaning |",
        "|---|---|",
        "| `description` | text |",
        "| `scenario` | **required**: the baseline scenario, a name or a path |",
        "| `runs` | whole number in [1, 1e8]; with a `[sweep]` it may be omitted (the grid's "
        "points x repeats) |",
        "| `seed` | **required**: root seed, whole number in [0, 2^63) |",
        "| `chunk_size` | runs per results chunk, [1, 1e6], default 200 |",
        "| `require_success` | the qualification gate: a probability in [0, 1]; `chute "
        "campaign` exits 1 when the 95% Wilson lower bound of P(success) is below it "
        "(`--require-success` overrides it, and judges a directory written without it) |",
        "| `run` | table overriding the baseline's `[run]`: "
        + ", ".join(f"`{k}`" for k in c["run"]) + " |",
        "| `dispersions` | table: one entry per dispersed quantity (below) |",
        "| `sweep` | table: a grid over one or two quantities (below) |",
        "",
        "### [dispersions]",
        "",
        "Each key is a quantity with its unit suffix (`entry_velocity_fps`), or",
        "`\"fsw.NAME\"` for a flight-software parameter (in its own unit); the value is a",
        "bare number (fixed) or an inline table with `distribution` and its keys, in the",
        "key's unit:",
        "",
        "| distribution | keys |",
        "|---|---|",
        *(f"| `{d}` | " + ", ".join(f"`{k}`" for k in c["distributions"][d])
          + (", optional `weights`" if d == "choice" else "") + " |" for d in DISTRIBUTIONS),
        "",
        "| quantity | units | per channel |",
        "|---|---|---|",
    ]
    for name, (fam, _col, per_channel) in c["quantities"].items():
        units = ("text" if fam == "text" else "-" if fam == "dimensionless"
                 else ", ".join(UNIT_FAMILIES[fam]))
        key = name if fam in ("text", "dimensionless") else f"{name}_<unit>"
        out.append(f"| `{key}` | {units} | {'yes' if per_channel else 'no'} |")
    out += [
        "",
        "`m_over_cda` disperses a constant-C_D vehicle's m/(C_D A); `m_over_a` a table",
        "vehicle's m/A (the results column is named for which it is).",
        "`density_perturbation` is its own table: `distribution = \"lognormal_process\"`, "
        + ", ".join(f"`{k}_<unit>`" for k in c["perturbation"])
        + " (length units; `sigma_table` rows `[altitude, sigma]`, `reference_altitude`",
        "optional).",
        "",
        "### [sweep]",
        "",
        "One or two quantities (the dispersion keys above, not per channel, not also",
        "dispersed), each `{ values = [...] }` or `{ start = A, stop = B, count = N }`",
        "(N >= 2, evenly spaced); `repeats = R` runs each grid point R times (default 1).",
        "The runs are points x repeats: give `runs` equal to that, or leave it out.",
        "The summary and plots break the results down per sweep point.",
        "",
    ]
    return "\n".join(out)


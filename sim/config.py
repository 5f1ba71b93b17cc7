"""Validated loading of TOML config tables with unit-suffixed keys.

Every physical key in a config file carries its unit in its name
(``surface_pressure_mb``, ``tropopause_altitude_ft``). A loader declares a
schema of :class:`Field` entries; :func:`parse_table` converts each value to SI
and collects *every* problem (unknown or misspelled key, missing unit, missing
required key, wrong type, non-finite or out-of-range value) before raising one
:class:`ConfigError` that names them all, so a user fixes a file in one pass.
"""

from __future__ import annotations

import contextlib
import contextvars
import difflib
import hashlib
import itertools
import math
import os
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flightsw.parameters import shown
from sim.units import UNIT_FAMILIES


class ConfigError(ValueError):
    """Bad configuration or bad command-line input.

    Parameters
    ----------
    problems : list of str
        One human-readable message per problem; each names the key, the value,
        its unit and the allowed range where those apply.
    source : str, optional
        The file or command the problems were found in.
    """

    def __init__(self, problems: list[str] | str, source: str = "") -> None:
        if isinstance(problems, str):
            problems = [problems]
        self.problems = list(problems)
        self.source = source
        head = f"{source}: " if source else ""
        if len(self.problems) == 1:
            text = head + self.problems[0]
        else:
            text = head + f"{len(self.problems)} problems:\n" + "\n".join(
                f"  - {p}" for p in self.problems
            )
        super().__init__(text)


@dataclass(frozen=True)
class Field:
    """One key of a config table.

    Parameters
    ----------
    name : str
        The key without its unit suffix (``surface_pressure``).
    family : str
        Unit family from :data:`sim.units.UNIT_FAMILIES`; ``"dimensionless"``
        keys have no suffix, ``"text"`` keys hold strings, ``"table"`` keys hold
        a list of ``[x, y]`` rows, ``"bool"`` keys hold booleans.
    minimum, maximum : float
        Allowed range in SI units (inclusive unless ``open_minimum`` /
        ``open_maximum``).
    required : bool
        Whether the key must be present.
    default : Any
        Value (SI) used when the key is absent and not required.
    description : str
        One line shown in messages and docs.
    choices : tuple of str
        Allowed values of a ``"text"`` field (empty: any string).
    integer : bool
        A whole number (a dimensionless count or seed), kept exact as an int: a float
        round trip would fly seed 2^53 + 1 as 2^53 and refuse 2^63 - 1 as above 2^63 - 1.
    """

    name: str
    family: str
    minimum: float = -math.inf
    maximum: float = math.inf
    required: bool = True
    default: Any = None
    description: str = ""
    open_minimum: bool = False
    open_maximum: bool = False
    choices: tuple[str, ...] = ()
    integer: bool = False

    def keys(self) -> list[str]:
        """All spellings of this field that carry a valid unit."""
        if self.family not in UNIT_FAMILIES:
            return [self.name]
        return [
            self.name + ("_" + suffix if suffix else "")
            for suffix in UNIT_FAMILIES[self.family]
        ]

    def range_text(self, factor: float = 1.0, suffix: str = "") -> str:
        """The allowed range expressed in the unit the user wrote."""
        lo = "(" if self.open_minimum else "["
        hi = ")" if self.open_maximum else "]"
        unit = f" {suffix}" if suffix else ""
        if self.integer:
            return f"{lo}{_fmt(self.minimum)}, {_fmt(self.maximum)}{hi} (whole numbers)"
        return (
            f"{lo}{_fmt(self.minimum / factor)}, {_fmt(self.maximum / factor)}{hi}{unit}"
        )


def _fmt(x: float) -> str:
    if isinstance(x, int):
        return str(x)
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.6g}"


#: The input files read while a :func:`recording_inputs` block is active (resolved path ->
#: sha256 of the bytes read), so a campaign's hash covers every file it was built from.
_INPUTS: contextvars.ContextVar[dict[str, str] | None] = contextvars.ContextVar(
    "chute_inputs", default=None)


@contextlib.contextmanager
def recording_inputs() -> Iterator[dict[str, str]]:
    """Record every config or data file read inside the block: ``{path: sha256}`` of the
    bytes each loader actually parsed (the files a campaign's results depend on)."""
    outer = _INPUTS.get()
    files: dict[str, str] = {}
    token = _INPUTS.set(files)
    try:
        yield files
    finally:
        _INPUTS.reset(token)
        if outer is not None:
            outer.update(files)


def note_input(path: Path, data: bytes) -> None:
    """Record a file a loader read (its bytes as parsed) in the active recording."""
    files = _INPUTS.get()
    if files is not None:
        files[str(path.resolve())] = hashlib.sha256(data).hexdigest()


def looks_like_path(text: str) -> bool:
    """A config value that names a file rather than a registry entry (``.toml`` or a
    directory separator in it)."""
    return text.endswith(".toml") or os.sep in text


def relative_to_file(value: Any, naming_file: Path) -> Any:
    """A path written in ``naming_file`` resolved against that file's directory (a name,
    an absolute path or a non-text value is returned as it is).

    Raises
    ------
    ConfigError
        The file does not exist there; when it does exist relative to the working
        directory (how paths in files were read before), the message says how to write it.
    """
    if not isinstance(value, str) or not looks_like_path(value) or Path(value).is_absolute():
        return value
    resolved = naming_file.parent / value
    if not resolved.exists() and Path(value).exists():
        try:
            hint = os.path.relpath(Path(value).resolve(), naming_file.parent.resolve())
        except ValueError:
            hint = str(Path(value).resolve())
        raise ConfigError(
            f"{naming_file}: '{value}' is not found beside it ({resolved}); a path in a "
            f"file is relative to that file, so write '{hint}' (the file at '{value}' is "
            "relative to the working directory)")
    return str(resolved)


def load_toml(path: str | Path, record: bool = True) -> dict[str, Any]:
    """Read a TOML file, turning syntax errors into :class:`ConfigError`.

    Parameters
    ----------
    path : str or Path
        File to read.
    record : bool
        Record it as an input of the active :func:`recording_inputs` block (False for
        a file only looked at, such as a registry listing).

    Returns
    -------
    dict
        The parsed document.
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config file not found: {p}")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise ConfigError(f"cannot read: {exc.strerror or exc}", str(p)) from None
    try:
        doc = tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ConfigError(f"not valid TOML: not UTF-8 text ({exc})", str(p)) from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"not valid TOML: {exc}", str(p)) from exc
    except ValueError:  # tomllib: an integer past Python's 4,300-digit limit
        raise ConfigError("not valid TOML here: it holds an integer of more than 4,300 "
                          "digits, which no key takes", str(p)) from None
    if record:
        note_input(p, data)
    return doc


def parse_table(
    table: dict[str, Any],
    fields: list[Field],
    context: str,
    problems: list[str],
    ignore: tuple[str, ...] = (),
) -> dict[str, Any]:
    """Convert a config table to SI values by a schema, collecting problems.

    Parameters
    ----------
    table : dict
        The raw TOML table.
    fields : list of Field
        The schema.
    context : str
        Prefix for messages (``"atmosphere G"``).
    problems : list of str
        Problems found are appended here; the caller raises once at the end.
    ignore : tuple of str
        Keys handled by the caller (e.g. ``kind``).

    Returns
    -------
    dict
        ``{field.name: SI value}`` for every field present or defaulted.
    """
    out: dict[str, Any] = {}
    spelled: dict[str, Field] = {}
    for f in fields:
        for k in f.keys():
            spelled[k] = f
    seen: dict[str, str] = {}
    for key, value in table.items():
        if key in ignore:
            continue
        field = spelled.get(key)
        if field is None:
            bare = {f.name: f for f in fields if f.family in UNIT_FAMILIES
                    and f.family != "dimensionless"}
            if key in bare:
                f = bare[key]
                problems.append(
                    f"{context}: key '{key}' has no unit; write it as one of "
                    + ", ".join(f"'{k}'" for k in f.keys())
                )
                continue
            close = difflib.get_close_matches(key, list(spelled), n=3, cutoff=0.6)
            hint = f" (did you mean {', '.join(repr(c) for c in close)}?)" if close else ""
            problems.append(
                f"{context}: unknown key '{key}'{hint}; valid keys: "
                + ", ".join(sorted({f.keys()[0] if len(f.keys()) == 1 else f.name + '_<unit>'
                                    for f in fields}))
            )
            continue
        if field.name in seen:
            problems.append(
                f"{context}: '{key}' and '{seen[field.name]}' both set {field.name}; give one"
            )
            continue
        seen[field.name] = key
        converted = _convert(key, value, field, context, problems)
        if converted is not None:
            out[field.name] = converted
    for f in fields:
        if f.name in out or f.name in seen:
            continue
        if f.required:
            problems.append(
                f"{context}: missing required key "
                + (" or ".join(f"'{k}'" for k in f.keys()))
                + (f" ({f.description})" if f.description else "")
            )
        else:
            out[f.name] = f.default
    return out


def _convert(
    key: str, value: Any, field: Field, context: str, problems: list[str]
) -> Any:
    fam = field.family
    if fam == "text":
        if not isinstance(value, str):
            problems.append(f"{context}: '{key}' must be a string, got {value!r}")
            return None
        if field.choices and value not in field.choices:
            problems.append(
                f"{context}: '{key}' = {value!r} is not one of "
                + ", ".join(repr(c) for c in field.choices)
            )
            return None
        return value
    if fam == "bool":
        if not isinstance(value, bool):
            problems.append(f"{context}: '{key}' must be true or false, got {value!r}")
            return None
        return value
    if fam == "table":
        return _convert_table(key, value, field, context, problems)
    suffix = key[len(field.name) + 1:] if len(key) > len(field.name) else ""
    factor = UNIT_FAMILIES[fam][suffix]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        problems.append(
            f"{context}: '{key}' must be a number, got {value!r}"
        )
        return None
    if isinstance(value, float) and not math.isfinite(value):
        problems.append(f"{context}: '{key}' = {value!r} is not finite")
        return None
    if field.integer:
        if isinstance(value, float) and not (value.is_integer() and abs(value) <= 2**53):
            problems.append(f"{context}: '{key}' = {value!r} must be a whole number, written "
                            "as one (a float above 2^53 is not exact); allowed "
                            + field.range_text())
            return None
        si: int | float = int(value)
    else:
        try:
            si = float(value) * factor
        except OverflowError:  # an integer beyond a float's range
            si = math.inf if value > 0 else -math.inf
    lo_bad = si < field.minimum or (field.open_minimum and si == field.minimum)
    hi_bad = si > field.maximum or (field.open_maximum and si == field.maximum)
    if lo_bad or hi_bad or (isinstance(si, float) and not math.isfinite(si)):
        unit_txt = suffix if suffix else "(dimensionless)"
        problems.append(
            f"{context}: '{key}' = {shown(value)} {unit_txt} is out of range; allowed "
            + field.range_text(factor, suffix)
            + (f" ({field.description})" if field.description else "")
        )
        return None
    return si if field.integer else float(si)


def _convert_table(
    key: str, value: Any, field: Field, context: str, problems: list[str]
) -> tuple[tuple[float, ...], tuple[float, ...]] | None:
    if not isinstance(value, list) or len(value) < 1:
        problems.append(f"{context}: '{key}' must be a non-empty list of [x, y] rows")
        return None
    xs: list[float] = []
    ys: list[float] = []
    for i, row in enumerate(value):
        if (
            not isinstance(row, list)
            or len(row) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in row)
        ):
            problems.append(f"{context}: '{key}' row {i} must be [x, y] numbers, got {row!r}")
            return None
        x, y = float(row[0]), float(row[1])
        if not (math.isfinite(x) and math.isfinite(y)):
            problems.append(f"{context}: '{key}' row {i} = {row!r} is not finite")
            return None
        xs.append(x)
        ys.append(y)
    if any(b <= a for a, b in itertools.pairwise(xs)):
        problems.append(f"{context}: '{key}' x values must be strictly increasing")
        return None
    if any(not (field.minimum <= y <= field.maximum)
           or (field.open_minimum and y == field.minimum)
           or (field.open_maximum and y == field.maximum) for y in ys):
        problems.append(
            f"{context}: '{key}' y values must lie in {field.range_text()}"
        )
        return None
    return tuple(xs), tuple(ys)


def configs_dir(kind: str = "") -> Path:
    """The configs folder: ``$CHUTE_CONFIGS``, else the checkout's top-level ``configs/``,
    else the copy installed inside the package (``sim/configs``, importlib.resources).

    Parameters
    ----------
    kind : str
        Sub-folder (``"atmospheres"``, ``"planets"``, ``"vehicles"``), or empty.
    """
    env = os.environ.get("CHUTE_CONFIGS")
    if env:
        root = Path(env)
    else:
        # a checkout: configs/ beside the project file (site-packages/configs, which
        # another distribution could install, is not ours)
        top = Path(__file__).resolve().parents[1]
        checkout = top / "configs"
        ours = checkout.is_dir() and (top / "pyproject.toml").is_file()
        root = checkout if ours else installed_configs()
    return root / kind if kind else root


def installed_configs() -> Path:
    """The configs shipped in the wheel (``sim/configs``; setup.py puts them there)."""
    from importlib.resources import files

    # a wheel installs as plain files, so the resource is a real directory
    return Path(str(files("sim").joinpath("configs")))

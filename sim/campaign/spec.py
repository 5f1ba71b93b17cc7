"""Campaign files: the baseline scenario, dispersions, sweeps, and run i's inputs.

A campaign TOML (``configs/campaigns/``)::

    description = "..."
    scenario = "nominal"          # baseline scenario (name or path)
    runs = 2000
    seed = 20261213               # root seed
    chunk_size = 200              # runs per results chunk (optional)

    [run]                         # overrides of the baseline's [run] options
    stop_after_deploy_s = 0.0

    [dispersions]                 # key = quantity with its unit suffix
    entry_flight_path_angle_deg = { distribution = "uniform", low = -70.0, high = -50.0 }
    entry_velocity_fps = { distribution = "normal", mean = 25000.0, std = 150.0 }
    atmosphere = { distribution = "choice", values = ["G", "H", "I", "J"] }
    density_scale = {distribution = "truncated_normal", mean = 1, std = 0.1, low = 0.7, high = 1.3}
    accel_bias_mps2 = { distribution = "normal", mean = 0.0, std = 0.5 }   # per channel
    "fsw.deploy_ratio" = { distribution = "uniform", low = 0.11, high = 0.13 }

    [dispersions.density_perturbation]   # its own table (an inline table is one line)
    distribution = "lognormal_process"
    sigma_table_km = [[0, 0.02], [60, 0.10], [130, 0.25]]
    correlation_length_km = 10.0

    [sweep]                       # optional: a grid over one or two quantities
    entry_flight_path_angle_deg = { values = [-30.0, -60.0, -90.0] }
    repeats = 10                  # runs per grid point (runs = points x repeats)

Distributions: ``fixed`` (``value``; a bare number is fixed too), ``uniform``
(``low``, ``high``), ``normal`` (``mean``, ``std``), ``truncated_normal``
(``mean``, ``std``, ``low``, ``high``), ``choice`` (``values``, optional
``weights``). Parameters are in the key's unit.

``density_perturbation`` multiplies the density by 1 + delta(h), a lognormal
factor of mean 1 and standard deviation sigma(h) (the table's fractions, linear
between rows) whose logarithm is a Gaussian process in altitude of exponential
correlation of the given length (:mod:`sim.physics.perturbation`): the density
stays positive for every draw. ``"gaussian_process"``, the distribution's earlier
name, is read as ``"lognormal_process"`` (the process is the logarithm's). Run i
draws its profile from stream ``crc32("density_perturbation")``. Its results column holds delta at
``reference_altitude_<unit>`` (default: the altitude of the baseline's nominal
peak deceleration, its truth flown once), the one number a sensitivity study
can rank; the whole profile is a pure function of (seed, i).

Run i's inputs are a pure function of (campaign, root seed, i): dispersion
``name`` on channel c draws :func:`sim.rng.uniform` of stream
``0x80000000 | crc32(name)`` at counter c for run i, transformed by the
distribution's inverse CDF (``scipy.special.ndtri`` for the normals). Adding a
dispersion never changes another's draws.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import zlib
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, NamedTuple

from flightsw.parameters import PARAMETERS, ParameterError, build_params, shown
from sim.closedloop.scenario import (
    NO_OVERRIDES,
    Overrides,
    Scenario,
    flown_case,
    overlay,
    read_scenario_table,
    scenario_from_table,
)
from sim.config import (
    ConfigError,
    configs_dir,
    load_toml,
    looks_like_path,
    recording_inputs,
    relative_to_file,
)
from sim.physics.atmosphere import Atmosphere, available_atmospheres, load_atmosphere
from sim.physics.perturbation import MAX_SIGMA, NODES_PER_LENGTH, DensityPerturbation
from sim.physics.vehicle import Vehicle
from sim.rng import uniform
from sim.units import UNIT_FAMILIES

#: Dispersable quantities: name -> (unit family, canonical column unit suffix,
#: per channel). ``fsw.<parameter>`` keys take the parameter's own unit.
QUANTITIES: dict[str, tuple[str, str, bool]] = {
    "entry_flight_path_angle": ("angle", "deg", False),
    "entry_velocity": ("velocity", "mps", False),
    "entry_altitude": ("length", "m", False),
    "m_over_cda": ("mass_per_area", "kg_m2", False),
    "m_over_a": ("mass_per_area", "kg_m2", False),
    "lift_to_drag": ("dimensionless", "", False),
    "atmosphere": ("text", "", False),
    "density_scale": ("dimensionless", "", False),
    "accel_bias": ("acceleration", "mps2", True),
    "accel_scale_factor_error": ("dimensionless", "", True),
    "accel_noise_density": ("noise_density", "mps2_rthz", True),
    "aoa_amplitude": ("angle", "deg", False),
    "aoa_frequency": ("frequency", "hz", False),
}


def _fixed_ppf(p: dict[str, Any], u: float) -> Any:
    return p["value"]


def _uniform_ppf(p: dict[str, Any], u: float) -> float:
    return p["low"] + u * (p["high"] - p["low"])


def _normal_ppf(p: dict[str, Any], u: float) -> float:
    from scipy.special import ndtri  # deferred: scipy import is slow

    return p["mean"] + p["std"] * float(ndtri(u))


def _truncated_normal_ppf(p: dict[str, Any], u: float) -> float:
    return truncated_normal_ppf(u, p["mean"], p["std"], p["low"], p["high"])


def _choice_ppf(p: dict[str, Any], u: float) -> Any:
    acc = 0.0
    for v, w in zip(p["values"], p["weights"], strict=True):
        acc += w
        if u < acc:
            return v
    return p["values"][-1]


def _interval_problems(p: dict[str, Any]) -> list[str]:
    return [] if p["low"] < p["high"] else ["needs low < high"]


def _std_problems(p: dict[str, Any]) -> list[str]:
    return [] if p["std"] > 0 else ["std must be > 0"]


def _bounds(p: dict[str, Any]) -> list[Any]:
    return [p["low"], p["high"]]


class Distribution(NamedTuple):
    """A dispersion's distribution: its keys, their checks, its inverse CDF and support.

    Attributes
    ----------
    name : str
        As written in ``distribution = ...``.
    needs : frozenset of str
        The keys it must have (besides ``distribution``); ``optional`` may be given too.
    ppf : callable
        ``ppf(params, u)``: the value at probability ``u`` in [0, 1) (the draw's inverse
        CDF; a fixed value ignores ``u``). ``params`` are in the column's unit.
    problems : callable
        ``problems(params)``: what is wrong between its numbers (each a phrase).
    edges : callable
        ``edges(params)``: the values a support probe always tries (its bounds; every
        value of a fixed or choice distribution).
    probed : bool
        Whether the probe tries the quantiles :data:`SUPPORT_PROBES` too.
    """

    name: str
    needs: frozenset[str]
    ppf: Callable[[dict[str, Any], float], Any]
    problems: Callable[[dict[str, Any]], list[str]] = lambda p: []
    edges: Callable[[dict[str, Any]], list[Any]] = lambda p: []
    probed: bool = True
    optional: frozenset[str] = frozenset()


#: The distributions a dispersion may name, in the order the docs list them.
DISTRIBUTION_TABLE: dict[str, Distribution] = {d.name: d for d in (
    Distribution("fixed", frozenset({"value"}), _fixed_ppf,
                 edges=lambda p: [p["value"]], probed=False),
    Distribution("uniform", frozenset({"low", "high"}), _uniform_ppf,
                 problems=_interval_problems, edges=_bounds),
    Distribution("normal", frozenset({"mean", "std"}), _normal_ppf, problems=_std_problems),
    Distribution("truncated_normal", frozenset({"mean", "std", "low", "high"}),
                 _truncated_normal_ppf,
                 problems=lambda p: _std_problems(p) + _interval_problems(p), edges=_bounds),
    Distribution("choice", frozenset({"values"}), _choice_ppf,
                 edges=lambda p: list(p["values"]), probed=False,
                 optional=frozenset({"weights"})),
)}
DISTRIBUTIONS = tuple(DISTRIBUTION_TABLE)
_DIST_KEYS = {d.name: set(d.needs) for d in DISTRIBUTION_TABLE.values()}
_TOP_KEYS = {"description", "scenario", "runs", "seed", "chunk_size", "require_success", "run",
             "dispersions",
             "sweep"}
_RUN_KEYS = {"rk4_substeps", "max_time_s", "stop_after_deploy_s", "stop_altitude_m",
             "stop_altitude_km", "stop_altitude_ft"}
MAX_RUNS = 100_000_000
_PARAM_BY_NAME = {p.name: p for p in PARAMETERS}


@dataclass(frozen=True)
class Dispersion:
    """One dispersed quantity, its parameters converted to the column's unit."""

    key: str
    column: str
    quantity: str
    per_channel: bool
    distribution: str
    params: dict[str, Any]
    stream: int


@dataclass(frozen=True)
class SweepAxis:
    """One grid axis: the quantity and its values (column units)."""

    key: str
    column: str
    quantity: str
    values: tuple[Any, ...]


@dataclass(frozen=True)
class CampaignSpec:
    """A validated campaign."""

    name: str
    path: str
    description: str
    scenario_name: str
    baseline: Scenario
    runs: int
    seed: int
    chunk_size: int
    dispersions: tuple[Dispersion, ...]
    sweep: tuple[SweepAxis, ...]
    repeats: int
    #: the resolved campaign and baseline tables, hashed into ``config_hash``
    document: dict[str, Any]
    #: every file the campaign was built from: (resolved path, sha256 of its bytes)
    inputs: tuple[tuple[str, str], ...] = ()
    #: sha256 of the code that flies it (:func:`sim.files.source_digest`)
    code: str = ""
    #: the qualification gate: the least 95% Wilson lower bound of P(success) the
    #: campaign must show (``require_success``; None: no gate)
    require_success: float | None = None
    #: the trigger's code the campaign flies: ``"python"`` (flightsw.trigger) or ``"c"``
    #: (flightsw/c through a compiled call; the same rows bit for bit)
    fsw_core: str = "python"

    @property
    def config_hash(self) -> str:
        """sha256 of the resolved configuration (campaign, baseline, runs, seed), the
        contents of every input file and the code. Where the files are is not part of
        it (their contents are): the path-valued keys are left out."""
        identity = {**self.document, "campaign": _without_paths(self.document["campaign"]),
                    "scenario": _without_paths(self.document["scenario"]),
                    "fsw": {**self.document["fsw"], "source": ""},
                    "input_sha256": sorted({d for _, d in self.inputs}), "code": self.code}
        text = json.dumps(identity, sort_keys=True, separators=(",", ":"), default=str)
        return hashlib.sha256(text.encode()).hexdigest()

    def results_hash(self, keep_history: int) -> str:
        """The hash a results directory is keyed by: :attr:`config_hash` with the
        number of kept histories (which changes what the chunks hold) folded in.

        With no histories kept it is the config hash itself, so directories
        written before histories entered the key still resume. The C core folds in too
        (``:fsw_core=c``): a directory holds the rows of the code its manifest names,
        never a mix.
        """
        key = self.config_hash
        if keep_history > 0:
            key = hashlib.sha256(f"{key}:keep_history={int(keep_history)}".encode()).hexdigest()
        if self.fsw_core != "python":
            key = hashlib.sha256(f"{key}:fsw_core={self.fsw_core}".encode()).hexdigest()
        return key


#: Keys of a campaign or scenario table that name a file: their contents are hashed, their
#: paths are not.
_PATH_KEYS = ("scenario", "base", "vehicle", "atmosphere", "fsw")


def _without_paths(table: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in table.items()
            if not (k in _PATH_KEYS and isinstance(v, str) and looks_like_path(v))}


def campaign_path(name_or_path: str | Path) -> Path:
    """A campaign file by path or by name in ``configs/campaigns/``."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return p
    return configs_dir("campaigns") / f"{name_or_path}.toml"


def _split_key(key: str) -> tuple[str, str, float] | None:
    """(quantity, unit suffix, factor to SI) of a dispersion key, or None."""
    for q, (family, _, _) in QUANTITIES.items():
        if family in ("text", "dimensionless"):
            if key == q:
                return q, "", 1.0
            continue
        for suffix, factor in UNIT_FAMILIES[family].items():
            if key == f"{q}_{suffix}":
                return q, suffix, factor
    return None


def _column(quantity: str) -> str:
    _family, unit, _ = QUANTITIES[quantity]
    return f"{quantity}_{unit}" if unit else quantity


def _stream(name: str) -> int:
    # high bit set: never one of the fixed stream ids (channels, timing)
    return 0x80000000 | (zlib.crc32(name.encode()) & 0x7FFFFFFF)


def _number(x: Any) -> bool:
    """A finite number a float holds (an integer beyond a float's range is not one)."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return False
    try:
        return math.isfinite(x)
    except OverflowError:
        return False


#: The correlated density perturbation's key and distribution (module docstring), and the
#: distribution's earlier name, read as it.
PERTURBATION_KEY = "density_perturbation"
PROCESS_DISTRIBUTION = "lognormal_process"
PROCESS_NAMES = (PROCESS_DISTRIBUTION, "gaussian_process")
_GP_KEYS = ("sigma_table", "correlation_length", "reference_altitude")


def _length_key(value: dict[str, Any], base: str, ctx: str, problems: list[str]
                ) -> tuple[Any, float] | None:
    """(value, factor to m) of ``base_<length unit>`` in a table, or None if absent."""
    found = [(k, f) for k in value for u, f in UNIT_FAMILIES["length"].items()
             if k == f"{base}_{u}"]
    if len(found) > 1:
        problems.append(f"{ctx}: {base} is given twice ({', '.join(k for k, _ in found)})")
    return (value[found[0][0]], found[0][1]) if found else None


def _parse_perturbation(value: Any, problems: list[str]) -> Dispersion | None:
    """``density_perturbation = { distribution = "lognormal_process", sigma_table_km = [[h,
    sigma], ...], correlation_length_km = L, reference_altitude_km = h_ref (optional) }``."""
    ctx = f"[dispersions] {PERTURBATION_KEY}"
    units = "|".join(UNIT_FAMILIES["length"])
    if not isinstance(value, dict) or value.get("distribution") not in PROCESS_NAMES:
        problems.append(f'{ctx}: needs a table with distribution = "{PROCESS_DISTRIBUTION}", '
                        f"sigma_table_<{units}> = [[altitude, sigma], ...] and "
                        f"correlation_length_<{units}>")
        return None
    n0 = len(problems)
    allowed = {"distribution"} | {f"{b}_{u}" for b in _GP_KEYS for u in UNIT_FAMILIES["length"]}
    for k in sorted(set(value) - allowed):
        problems.append(f"{ctx}: unknown key {k!r}; allowed: distribution, "
                        + ", ".join(f"{b}_<{units}>" for b in _GP_KEYS))
    table = _length_key(value, "sigma_table", ctx, problems)
    length = _length_key(value, "correlation_length", ctx, problems)
    ref = _length_key(value, "reference_altitude", ctx, problems)
    rows: list[tuple[float, float]] = []
    if table is None:
        problems.append(f"{ctx}: needs sigma_table_<{units}> = [[altitude, sigma], ...]")
    else:
        raw, f = table
        if not (isinstance(raw, list) and len(raw) >= 2 and all(
                isinstance(r, list) and len(r) == 2 and all(_number(x) for x in r)
                for r in raw)):
            problems.append(f"{ctx}: sigma_table must be at least two [altitude, sigma] rows "
                            "of finite numbers")
        else:
            rows = [(float(h) * f, float(sg)) for h, sg in raw]
            if any(b[0] <= a[0] for a, b in itertools.pairwise(rows)):
                problems.append(f"{ctx}: sigma_table altitudes must be strictly increasing")
            bad = [sg for _, sg in rows if not 0.0 <= sg <= MAX_SIGMA]
            if bad:
                problems.append(f"{ctx}: sigma values {bad} are outside [0, {MAX_SIGMA}] (the "
                                "standard deviation of the density factor, a fraction of the "
                                f"mean; above {MAX_SIGMA} it is another reference atmosphere, "
                                "not a perturbation of this one)")
    length_m = math.nan
    if length is None:
        problems.append(f"{ctx}: needs correlation_length_<{units}>")
    elif not (_number(length[0]) and length[0] > 0):
        problems.append(f"{ctx}: correlation_length = {shown(length[0])} must be a finite "
                        "number > 0")
    else:
        length_m = float(length[0]) * length[1]
        if rows and (rows[-1][0] - rows[0][0]) / length_m * NODES_PER_LENGTH > 1e6:
            problems.append(f"{ctx}: correlation_length = {length[0]!r} is too short for the "
                            "table's span (more than 10^6 grid nodes)")
    ref_m = None
    if ref is not None:
        if not _number(ref[0]):
            problems.append(f"{ctx}: reference_altitude = {shown(ref[0])} is not a finite "
                            "number")
        else:
            ref_m = float(ref[0]) * ref[1]
    if len(problems) > n0:
        return None
    model = DensityPerturbation(tuple(h for h, _ in rows), tuple(sg for _, sg in rows),
                                length_m, _stream(PERTURBATION_KEY))
    return Dispersion(PERTURBATION_KEY, PERTURBATION_KEY, PERTURBATION_KEY, False,
                      PROCESS_DISTRIBUTION, {"model": model, "reference_altitude_m": ref_m},
                      model.stream)


def _parse_dispersion(key: str, value: Any, problems: list[str]) -> Dispersion | None:
    ctx = f"[dispersions] {key}"
    if key == PERTURBATION_KEY:
        return _parse_perturbation(value, problems)
    if key.startswith("fsw."):
        pname = key[4:]
        p = _PARAM_BY_NAME.get(pname)
        if p is None:
            problems.append(f"{ctx}: unknown flight-software parameter {pname!r} "
                            "(see `chute fsw params`)")
            return None
        quantity, factor, column = key, 1, f"fsw_{pname}"  # 1: whole numbers stay whole
        text = p.kind == "choice"
    else:
        split = _split_key(key)
        if split is None:
            known = ", ".join(
                f"{q}" + ("" if QUANTITIES[q][0] in ("text", "dimensionless")
                          else f"_<{'|'.join(UNIT_FAMILIES[QUANTITIES[q][0]])}>")
                for q in QUANTITIES)
            problems.append(f"{ctx}: unknown quantity or missing/wrong unit suffix; known: "
                            f"{known}, fsw.<parameter>")
            return None
        quantity, _suffix, factor = split
        column = _column(quantity)
        text = quantity == "atmosphere"
        # column unit may differ from the key's (deg vs rad, fps vs mps)
        fam, col_unit, _ = QUANTITIES[quantity]
        if fam not in ("text", "dimensionless"):
            factor = factor / UNIT_FAMILIES[fam][col_unit]
    if not isinstance(value, dict):
        value = {"distribution": "fixed", "value": value}
    dist = value.get("distribution")
    if dist not in DISTRIBUTIONS:
        problems.append(f"{ctx}: distribution = {dist!r}; allowed: {', '.join(DISTRIBUTIONS)}")
        return None
    kind = DISTRIBUTION_TABLE[dist]
    need = set(kind.needs)
    allowed = need | kind.optional | {"distribution"}
    for k in sorted(set(value) - allowed):
        problems.append(f"{ctx}: unknown key {k!r} for a {dist} distribution; allowed: "
                        f"{', '.join(sorted(allowed - {'distribution'}))}")
    missing = sorted(need - set(value))
    if missing:
        problems.append(f"{ctx}: a {dist} distribution needs {', '.join(missing)}")
        return None
    n0 = len(problems)
    params: dict[str, Any] = {}
    if dist == "choice":
        vals = value["values"]
        if not isinstance(vals, list) or not vals:
            problems.append(f"{ctx}: values must be a non-empty list")
            return None
        if text:
            if quantity == "atmosphere":
                known = available_atmospheres()
                bad = [v for v in vals if v not in known]
                if bad:
                    problems.append(f"{ctx}: unknown atmospheres {bad}; known: "
                                    f"{', '.join(known)}")
            params["values"] = list(vals)
        elif not all(_number(v) for v in vals):
            problems.append(f"{ctx}: values must be finite numbers")
        else:
            params["values"] = [v * factor for v in vals]
        w = value.get("weights", [1.0] * len(vals))
        if not (isinstance(w, list) and len(w) == len(vals) and all(_number(x) and x >= 0
                                                                    for x in w)
                and sum(w) > 0):
            problems.append(f"{ctx}: weights must be {len(vals)} non-negative numbers with a "
                            "positive sum")
        else:
            params["weights"] = [x / sum(w) for x in w]
    else:
        if text:
            if dist != "fixed":
                problems.append(f"{ctx}: a text quantity takes a fixed or choice distribution")
                return None
            params["value"] = value["value"]
        else:
            for k in sorted(need):
                if not _number(value[k]):
                    problems.append(f"{ctx}: {k} = {shown(value[k])} is not a finite number")
                else:
                    params[k] = value[k] * factor
            if len(problems) == n0:
                problems += [f"{ctx}: {problem}" for problem in kind.problems(params)]
    if len(problems) > n0:
        return None
    per_channel = False if key.startswith("fsw.") else QUANTITIES[quantity][2]
    return Dispersion(key, column, quantity, per_channel, dist, params, _stream(key))


def truncated_normal_ppf(u: float, mean: float, std: float, low: float, high: float) -> float:
    """The inverse CDF of a normal truncated to [low, high], sound in either tail.

    Parameters
    ----------
    u : float
        Probability, in [0, 1].
    mean, std : float
        The untruncated normal (std > 0).
    low, high : float
        Truncation bounds, low < high.

    Returns
    -------
    float
        x in [low, high] with P(X <= x | low <= X <= high) = u.

    Notes
    -----
    The naive ``ndtri(Phi(a) + u (Phi(b) - Phi(a)))`` loses every digit when both
    bounds lie far in the upper tail (Phi(a) and Phi(b) both round to 1, so every
    draw lands on the far bound). Here an interval in the upper tail is reflected
    into the lower one, where the CDF is computed in logs: with z = (x - mean)/std,
    log Phi(z) = log Phi(b) + log(r + u (1 - r)), r = Phi(a)/Phi(b) =
    exp(log_ndtr(a) - log_ndtr(b)), and z = ndtri_exp of that. ``log_ndtr`` is
    accurate to z ~ -1e150 and ``ndtri_exp`` inverts it, so neither tail loses
    precision (checked against ``scipy.stats.truncnorm.ppf`` in the tests).
    """
    from scipy.special import log_ndtr, ndtri_exp

    if u <= 0.0 or u >= 1.0:
        return low if u <= 0.0 else high
    a = (low - mean) / std
    b = (high - mean) / std
    upper = a > 0.0  # both bounds above the mean: reflect z -> -z (and u -> 1 - u)
    if upper:
        a, b, u = -b, -a, 1.0 - u
    la, lb = float(log_ndtr(a)), float(log_ndtr(b))
    r = math.exp(la - lb)
    z = float(ndtri_exp(lb + math.log(r + u * (1.0 - r)))) if r + u * (1.0 - r) > 0.0 else a
    x = mean + std * (-z if upper else z)
    # the last ulp of the inverse can step outside the interval
    return min(max(x, low), high)


def _draw(d: Dispersion, seed: int, run: int, channel: int) -> Any:
    p = d.params
    if d.distribution == PROCESS_DISTRIBUTION:  # a profile over altitude, not one number
        model = p["model"]
        return model.value_at(model.nodes(seed, run), p["reference_altitude_m"])
    return DISTRIBUTION_TABLE[d.distribution].ppf(p, uniform(seed, run, d.stream, channel))


def load_campaign(name_or_path: str | Path, runs: int | None = None,
                  seed: int | None = None, fsw: str | Path | None = None,
                  overrides: Overrides = NO_OVERRIDES) -> CampaignSpec:
    """Read and validate a campaign file (every problem reported at once).

    Every file it is built from (the campaign, the scenario and its ``base`` chain,
    the vehicle, each atmosphere it may fly with its profile, the planet, the
    parameter file) is recorded with the sha256 of its bytes (:attr:`CampaignSpec.inputs`),
    and the hash of the code that flies it (:func:`sim.files.source_digest`) too: both
    are part of :attr:`CampaignSpec.config_hash`, so a results directory is never
    resumed with an edited input or other code. A path in the campaign file is
    relative to it.

    Parameters
    ----------
    name_or_path : str or Path
        File, or name in ``configs/campaigns/``.
    runs, seed : int, optional
        Command-line overrides of ``runs`` and ``seed``.
    fsw : str or Path, optional
        A flight-software parameter file or name flown instead of the baseline
        scenario's (``--fsw``). Its values, resolved, are part of the campaign's
        document and so of its hash, whichever way they were given.
    overrides : Overrides, optional
        Settings laid over the baseline scenario (``--set``, ``--vehicle``, ...):
        part of the document and its hash, and recorded in the manifest.

    Raises
    ------
    ConfigError
        Naming every bad key, its value, unit and allowed range.
    """
    from sim.files import source_digest

    with recording_inputs() as files:
        spec = _read_campaign(name_or_path, runs, seed, fsw, overrides)
        # every atmosphere a run may fly, read now (and kept for the runs): a choice is
        # probed only until one value is accepted, so not all are read above
        names = {v for d in spec.dispersions if d.quantity == "atmosphere"
                 for v in d.params.get("values", [d.params.get("value")])}
        names |= {v for a in spec.sweep if a.quantity == "atmosphere" for v in a.values}
        for name in sorted(n for n in names if isinstance(n, str)):
            try:
                _ATMOSPHERES[name] = load_atmosphere(name)
            except ConfigError:
                pass  # refused runs are recorded as invalid_input, as before
    return replace(spec, inputs=tuple(sorted(files.items())), code=source_digest())


def _read_campaign(name_or_path: str | Path, runs: int | None, seed: int | None,
                   fsw: str | Path | None, overrides: Overrides) -> CampaignSpec:
    """The campaign file's sections read in order, each naming its own problems; one
    refusal names them all."""
    path = campaign_path(name_or_path)
    raw = load_toml(path)
    problems: list[str] = []
    for k in sorted(set(raw) - _TOP_KEYS):
        problems.append(f"unknown key {k!r}; allowed: {', '.join(sorted(_TOP_KEYS))}")
    scen_name = _read_scenario_name(raw, path, problems)
    n_runs, root, chunk = _read_counts(raw, runs, seed, overrides, problems)
    gate = raw.get("require_success")
    if gate is not None and (problem := gate_problem(gate, "require_success")):
        problems.append(problem)
        gate = None
    run_over = _read_run_table(raw, problems)
    raw = _with_dispersion_settings(raw, overrides, problems)
    dispersions = _read_dispersions(raw, problems)
    axes, repeats = _read_sweep(raw, [d.column for d in dispersions], n_runs, runs, problems)
    baseline, scen_table = _read_baseline(scen_name, run_over, fsw, overrides, problems)
    if baseline is not None:
        _check_against_baseline(baseline, dispersions, axes, problems)
        dispersions = [_with_reference_altitude(d, baseline, problems) for d in dispersions]
    if problems:
        raise ConfigError(problems, str(path))
    if axes and "runs" not in raw and runs is None:
        n_runs = math.prod(len(a.values) for a in axes) * repeats
    assert baseline is not None and isinstance(n_runs, int) and isinstance(root, int)
    assert isinstance(scen_name, str)
    # the parameter values themselves, not only the file's name: an edited parameter
    # file is another campaign
    document = {"campaign": raw, "scenario": scen_table, "runs": n_runs, "seed": root,
                "chunk_size": chunk,
                "fsw": {"source": baseline.fsw_name, "values": baseline.fsw_values}}
    if overrides.text:
        # only when given, so a directory written without overrides keeps its hash
        document["overrides"] = list(overrides.text)
    spec = CampaignSpec(
        name=path.stem, path=str(path), description=str(raw.get("description", "")),
        scenario_name=scen_name, baseline=baseline, runs=n_runs, seed=root, chunk_size=chunk,
        dispersions=tuple(dispersions), sweep=tuple(axes), repeats=repeats, document=document,
        require_success=None if gate is None else float(gate))
    _check_support(spec, problems)
    if problems:
        raise ConfigError(problems, str(path))
    return spec


def gate_problem(value: Any, name: str) -> str:
    """What is wrong with a qualification gate's value ("" if nothing): a probability in
    [0, 1] (a percentage is named as one)."""
    if _number(value) and 0.0 <= value <= 1.0:
        return ""
    hint = (f" (a percentage? give {value / 100:g} for {value:g}%)"
            if _number(value) and 1.0 < value <= 100.0 else "")
    return (f"{name} = {shown(value)} must be a probability in [0, 1], the least 95% "
            f"Wilson lower bound of P(success) to accept{hint}")


def _read_scenario_name(raw: dict[str, Any], path: Path, problems: list[str]) -> str | None:
    """``scenario``: the baseline's name or path (relative to the campaign file)."""
    scen_name = raw.get("scenario")
    if not isinstance(scen_name, str):
        problems.append("scenario: the baseline scenario's name or path is required")
        return None
    try:
        return relative_to_file(scen_name, path)
    except ConfigError as exc:
        problems.extend(exc.problems)
        return None


def _read_counts(raw: dict[str, Any], runs: int | None, seed: int | None,
                 overrides: Overrides, problems: list[str]) -> tuple[Any, Any, Any]:
    """``runs``, ``seed`` and ``chunk_size`` (the command line's over the file's), as
    given: a bad one is named and returned as it is."""
    n_runs = runs if runs is not None else raw.get("runs")
    root = seed if seed is not None else raw.get("seed")
    chunk = raw.get("chunk_size", 200)
    # with a [sweep] and no runs, the runs are the grid's (derived by the caller)
    derived_runs = n_runs is None and isinstance(raw.get("sweep"), dict) and bool(raw["sweep"])
    for key, v, lo, hi in (("runs", n_runs, 1, MAX_RUNS), ("seed", root, 0, 2**63 - 1),
                           ("chunk_size", chunk, 1, 1_000_000)):
        if key == "runs" and derived_runs:
            continue
        if v is None:
            problems.append(f"{key}: missing; give a whole number in [{lo}, {hi}]"
                            + (" (or a [sweep], whose grid sets it)" if key == "runs" else ""))
        elif not (isinstance(v, int) and not isinstance(v, bool) and lo <= v <= hi):
            problems.append(f"{key} = {shown(v)} must be a whole number in [{lo}, {hi}]")
    if "seed" in overrides.scenario:
        # each run's seed is drawn from the campaign's root seed; the baseline's is unused
        problems.append(f"--set seed={shown(overrides.scenario['seed'])}: a campaign's runs take "
                        "their seeds from its root seed, not the baseline scenario's; give "
                        "--seed for the root seed")
    return n_runs, root, chunk


def _read_run_table(raw: dict[str, Any], problems: list[str]) -> dict[str, Any]:
    """``[run]``: the integration settings laid over the baseline's."""
    run_over = raw.get("run", {})
    if not isinstance(run_over, dict):
        problems.append("[run] must be a table")
        return {}
    for k in sorted(set(run_over) - _RUN_KEYS):
        problems.append(f"[run] {k}: unknown key; allowed: {', '.join(sorted(_RUN_KEYS))}")
    return run_over


def _with_dispersion_settings(raw: dict[str, Any], overrides: Overrides,
                              problems: list[str]) -> dict[str, Any]:
    """The campaign table with ``--set dispersions.KEY.PARAM=V`` laid over its dispersions'
    tables (then read, and checked, as the file's own)."""
    if not overrides.dispersions:
        return raw
    table = raw.get("dispersions", {})
    disp = dict(table) if isinstance(table, dict) else {}
    for key, params in overrides.dispersions.items():
        given = ", ".join(f"--set dispersions.{key}.{p}" for p in params)
        if key not in disp:
            problems.append(f"{given}: the campaign disperses no {key!r}; its dispersions: "
                            + (", ".join(disp) or "none"))
        elif not isinstance(disp[key], dict):
            problems.append(f"{given}: {key} is a fixed value ({shown(disp[key])}), not a "
                            "distribution's table; give its table in the campaign file")
        else:
            disp[key] = {**disp[key], **params}
    return {**raw, "dispersions": disp}


def _read_dispersions(raw: dict[str, Any], problems: list[str]) -> list[Dispersion]:
    """``[dispersions]``: each quantity's distribution, on a random stream of its own."""
    disp_raw = raw.get("dispersions", {})
    if not isinstance(disp_raw, dict):
        problems.append("[dispersions] must be a table")
        disp_raw = {}
    dispersions = [d for k, v in disp_raw.items()
                   if (d := _parse_dispersion(k, v, problems)) is not None]
    streams: dict[int, str] = {}
    for d in dispersions:
        if d.stream in streams:
            problems.append(f"[dispersions] {d.key} and {streams[d.stream]} hash to the same "
                            "random stream; rename one")
        streams[d.stream] = d.key
    cols = [d.column for d in dispersions]
    for c in sorted({c for c in cols if cols.count(c) > 1}):
        problems.append(f"[dispersions]: {c} is given twice (in two units?)")
    return dispersions


def _read_sweep(raw: dict[str, Any], dispersed: list[str], n_runs: Any, runs: int | None,
                problems: list[str]) -> tuple[list[SweepAxis], int]:
    """``[sweep]``: one or two axes (values or start, stop, count) and ``repeats``; a
    quantity also in ``dispersed`` (its column) or per channel is refused."""
    sweep_raw = dict(raw.get("sweep", {})) if isinstance(raw.get("sweep", {}), dict) else None
    axes: list[SweepAxis] = []
    repeats = 1
    if sweep_raw is None:
        problems.append("[sweep] must be a table")
        return axes, repeats
    if not sweep_raw:
        return axes, repeats
    repeats = sweep_raw.pop("repeats", 1)
    if not (isinstance(repeats, int) and repeats >= 1):
        problems.append(f"[sweep] repeats = {shown(repeats)} must be a whole number >= 1")
        repeats = 1
    if not 1 <= len(sweep_raw) <= 2:
        problems.append(f"[sweep] grids over one or two quantities, not {len(sweep_raw)}")
    for k, v in sweep_raw.items():
        spec = v if isinstance(v, dict) else {}
        vals = spec.get("values")
        if isinstance(spec, dict) and {"start", "stop", "count"} <= set(spec):
            n = spec["count"]
            if isinstance(n, int) and n >= 2 and _number(spec["start"]) and _number(
                    spec["stop"]):
                vals = [spec["start"] + (spec["stop"] - spec["start"]) * j / (n - 1)
                        for j in range(n)]
        if not isinstance(vals, list) or not vals:
            problems.append(f"[sweep] {k}: needs values = [...] or start, stop, count (>= 2)")
            continue
        d = _parse_dispersion(k, {"distribution": "choice", "values": vals}, problems)
        if d is None:
            continue
        if d.per_channel:
            problems.append(f"[sweep] {k}: per-channel quantities cannot be swept")
            continue
        if d.column in dispersed:
            problems.append(f"[sweep] {k}: also dispersed in [dispersions]")
            continue
        axes.append(SweepAxis(k, d.column, d.quantity, tuple(d.params["values"])))
    if axes and isinstance(n_runs, int) and runs is None and "runs" in raw:
        grid = math.prod(len(a.values) for a in axes) * repeats
        if n_runs != grid:
            problems.append(f"runs = {n_runs} but the sweep has {grid} runs "
                            f"({' x '.join(str(len(a.values)) for a in axes)} points x "
                            f"{repeats} repeats); drop runs or make them equal")
    return axes, repeats


def _read_baseline(scen_name: str | None, run_over: dict[str, Any], fsw: str | Path | None,
                   overrides: Overrides,
                   problems: list[str]) -> tuple[Scenario | None, dict[str, Any]]:
    """The baseline scenario with the campaign's ``[run]``, ``--fsw`` and overrides laid
    over it, and its own table (None, {} when it cannot be read)."""
    if not isinstance(scen_name, str):
        return None, {}
    scen_table: dict[str, Any] = {}
    try:
        scen_table = read_scenario_table(scen_name)
        merged = dict(scen_table)
        merged["run"] = {**scen_table.get("run", {}), **run_over}
        if fsw is not None:
            merged["fsw"] = str(fsw)
        merged = overlay(merged, overrides)
        given = " with " + " ".join(overrides.text) if overrides.text else ""
        return scenario_from_table(merged, Path(scen_name).stem, scen_name + given,
                                   overrides), scen_table
    except ConfigError as exc:
        problems.extend(f"scenario {scen_name}: {p}" for p in exc.problems)
        return None, scen_table


#: Probabilities at which a dispersion's distribution is probed for a value the models
#: accept (with its bounds, where it has them).
SUPPORT_PROBES = (1e-12, 1e-6, 1e-3, 0.02, 0.1, 0.25, 0.5, 0.75, 0.9, 0.98, 1 - 1e-3,
                  1 - 1e-6, 1 - 1e-12)


def support_values(d: Dispersion) -> list[Any]:
    """Values spanning a dispersion's distribution: its bounds (if any) and the
    quantiles :data:`SUPPORT_PROBES` (every value of a fixed or choice distribution)."""
    kind = DISTRIBUTION_TABLE.get(d.distribution)
    if kind is None:  # a gaussian process: no support of one number
        return []
    quantiles = [kind.ppf(d.params, u) for u in SUPPORT_PROBES] if kind.probed else []
    return [*kind.edges(d.params), *quantiles]


def _check_support(spec: CampaignSpec, problems: list[str]) -> None:
    """A dispersion or sweep axis none of whose values the models accept would only
    give invalid rows: refuse it before any run. Each is probed alone, every other
    input at the baseline's value; one accepted value is enough (a distribution
    partly outside is allowed: those runs are recorded as ``invalid_input``)."""
    quiet = replace(spec, dispersions=(), sweep=())
    base = run_inputs(quiet, 0)
    for column in fsw_columns(spec):
        name = column[4:]
        base[column] = spec.baseline.fsw_values.get(name, _PARAM_BY_NAME[name].default)
    n_ch = len(spec.baseline.imu_channels)
    probes = [(f"[dispersions] {d.key}", d.column, d.per_channel, support_values(d))
              for d in spec.dispersions if d.distribution != PROCESS_DISTRIBUTION]
    probes += [(f"[sweep] {a.key}", a.column, False, list(a.values)) for a in spec.sweep]
    for where, column, per_channel, values in probes:
        refusal = ""
        for v in values:
            inputs = dict(base)
            for c in (f"{column}_ch{c}" for c in range(n_ch)) if per_channel else (column,):
                inputs[c] = v
            try:
                run_scenario(spec, 0, inputs)
                break
            except (ConfigError, ValueError) as exc:
                refusal = refusal or str(exc)
        else:
            if values:
                shown = [v for v in values if not isinstance(v, str)]
                span = (f" ({min(shown):.6g} to {max(shown):.6g})" if shown else "")
                problems.append(f"{where}: lies wholly outside what the models accept: every "
                                f"value probed across it{span} is refused, e.g. {refusal}")


def _with_reference_altitude(d: Dispersion, base: Scenario, problems: list[str]
                             ) -> Dispersion:
    """The perturbation's recorded altitude: as given, else the baseline's nominal
    peak-deceleration altitude (its truth flown once); checks the table's cover."""
    if d.distribution != PROCESS_DISTRIBUTION:
        return d
    model = d.params["model"]
    top = model.altitudes_m[-1]
    if top < base.case.entry_altitude_m:
        problems.append(f"[dispersions] {PERTURBATION_KEY}: sigma_table ends at "
                        f"{top / 1000.0:g} km, below the entry altitude "
                        f"{base.case.entry_altitude_m / 1000.0:g} km; extend it")
    if d.params["reference_altitude_m"] is not None:
        return d
    from sim.closedloop.flight import reference_peak

    h_ref = reference_peak(base).altitude_m
    return replace(d, params={**d.params, "reference_altitude_m": h_ref})


def _check_against_baseline(base: Scenario, dispersions: list[Dispersion],
                            axes: list[SweepAxis], problems: list[str]) -> None:
    quantities = {d.quantity for d in dispersions} | {a.quantity for a in axes}
    if "m_over_cda" in quantities and not base.case.vehicle.constant_cd:
        problems.append("m_over_cda: dispersing m/(C_D A) needs a constant-C_D vehicle; "
                        f"{base.case.vehicle.name} has a C_D(Mach) table (disperse m_over_a)")
    if "m_over_a" in quantities and base.case.vehicle.constant_cd:
        problems.append("m_over_a: dispersing m/A needs a vehicle with a C_D(Mach) table; "
                        f"{base.case.vehicle.name} has constant C_D (disperse m_over_cda)")
    for d in dispersions:
        if not d.key.startswith("fsw."):
            continue
        kind = _PARAM_BY_NAME[d.key[4:]].kind
        if kind == "choice" and d.distribution != "fixed":
            problems.append(f"{d.key}: a choice parameter can only be fixed in a campaign")
        if kind == "int" and not (d.distribution == "fixed" and isinstance(
                d.params["value"], int)) and not (d.distribution == "choice" and all(
                isinstance(x, int) for x in d.params["values"])):
            problems.append(f"{d.key}: a whole-number parameter takes a fixed or choice "
                            "distribution of whole numbers")


def sweep_point(spec: CampaignSpec, run: int) -> dict[str, Any]:
    """Grid values of run ``run`` (empty without a sweep); the first axis varies slowest."""
    if not spec.sweep:
        return {}
    point = run // spec.repeats
    out: dict[str, Any] = {}
    for axis in reversed(spec.sweep):
        n = len(axis.values)
        out[axis.column] = axis.values[point % n]
        point //= n
    return out


def mass_column(vehicle: Vehicle) -> str:
    """The input column of the vehicle's mass parameter, named by what it holds:
    ``m_over_cda_kg_m2`` (m/(C_D A)) for constant C_D, ``m_over_a_kg_m2`` (m/A) with a
    C_D(Mach) table."""
    return "m_over_cda_kg_m2" if vehicle.constant_cd else "m_over_a_kg_m2"


def run_inputs(spec: CampaignSpec, run: int) -> dict[str, Any]:
    """Every input column of run ``run`` (canonical units), a pure function of (spec, run)."""
    base = spec.baseline
    case = base.case
    ch = base.imu_channels
    vals: dict[str, Any] = {
        # the entry columns are in the frame the baseline gives its entry in
        "entry_flight_path_angle_deg": math.degrees(base.entry.flight_path_angle_rad),
        "entry_velocity_mps": base.entry.velocity_mps,
        "entry_altitude_m": case.entry_altitude_m,
        mass_column(case.vehicle): case.vehicle.mass_over_area_kg_m2,
        "lift_to_drag": case.vehicle.lift_to_drag,
        "atmosphere": case.atmosphere.name,
        "density_scale": base.density_scale,
        "aoa_amplitude_deg": math.degrees(base.aoa.amplitude_rad),
        "aoa_frequency_hz": base.aoa.frequency_hz,
    }
    for c in range(3):
        m = ch[c] if c < len(ch) else None
        vals[f"accel_bias_mps2_ch{c}"] = m.bias_mps2 if m else math.nan
        vals[f"accel_scale_factor_error_ch{c}"] = m.scale_factor_error if m else math.nan
        vals[f"accel_noise_density_mps2_rthz_ch{c}"] = (m.noise_density_mps2_rthz if m
                                                        else math.nan)
    for d in spec.dispersions:
        if d.per_channel:
            for c in range(len(ch)):
                vals[f"{d.column}_ch{c}"] = _draw(d, spec.seed, run, c)
        else:
            vals[d.column] = _draw(d, spec.seed, run, 0)
    vals.update(sweep_point(spec, run))
    return vals


_ATMOSPHERES: dict[str, Atmosphere] = {}


def _atmosphere(name: str) -> Atmosphere:
    if name not in _ATMOSPHERES:
        _ATMOSPHERES[name] = load_atmosphere(name)
    return _ATMOSPHERES[name]


def fsw_columns(spec: CampaignSpec) -> list[str]:
    """Input columns of the dispersed or swept flight-software parameters."""
    return [d.column for d in spec.dispersions if d.key.startswith("fsw.")] + [
        a.column for a in spec.sweep if a.key.startswith("fsw.")]


def run_scenario(spec: CampaignSpec, run: int, inputs: dict[str, Any] | None = None
                 ) -> Scenario:
    """The scenario run ``run`` flies: the baseline with its inputs applied.

    Raises
    ------
    ConfigError
        If a drawn input is outside what the models accept (recorded by the
        campaign as a failed run, never dropped).
    """
    v = inputs if inputs is not None else run_inputs(spec, run)
    base = spec.baseline
    case = base.case
    vehicle = case.vehicle
    column = mass_column(vehicle)
    if (v[column] != vehicle.mass_over_area_kg_m2
            or v["lift_to_drag"] != vehicle.lift_to_drag):
        if not v[column] > 0.0:
            raise ConfigError(f"{column[:-6]} = {v[column]!r} kg/m^2 must be > 0")
        vehicle = replace(vehicle, mass_over_area_kg_m2=float(v[column]),
                          lift_to_drag=float(v["lift_to_drag"]))
    atm = case.atmosphere if v["atmosphere"] == case.atmosphere.name else _atmosphere(
        v["atmosphere"])
    given = replace(base.entry, velocity_mps=float(v["entry_velocity_mps"]),
                    flight_path_angle_rad=math.radians(v["entry_flight_path_angle_deg"]))
    new_case = flown_case(given, atm, vehicle, float(v["entry_altitude_m"]), case.gravity_model,
                          case.flat_planet, case.ground_altitude_m)
    channels = tuple(
        replace(m, bias_mps2=float(v[f"accel_bias_mps2_ch{c}"]),
                scale_factor_error=float(v[f"accel_scale_factor_error_ch{c}"]),
                noise_density_mps2_rthz=float(v[f"accel_noise_density_mps2_rthz_ch{c}"]))
        for c, m in enumerate(base.imu_channels))
    for c, m in enumerate(channels):
        if not (m.noise_density_mps2_rthz >= 0.0):
            raise ConfigError(f"accel_noise_density channel {c} = "
                              f"{m.noise_density_mps2_rthz!r} mps2_rthz must be >= 0")
    aoa = replace(base.aoa, amplitude_rad=math.radians(v["aoa_amplitude_deg"]),
                  frequency_hz=float(v["aoa_frequency_hz"]))
    if not v["density_scale"] > 0.0:
        raise ConfigError(f"density_scale = {v['density_scale']!r} must be > 0")
    fsw = base.fsw
    fsw_values = base.fsw_values
    cols = fsw_columns(spec)
    if cols:
        fsw_values = {**base.fsw_values, **{c[4:]: v[c] for c in cols}}
        try:
            fsw = build_params(fsw_values)
        except ParameterError as exc:
            raise ConfigError(exc.problems) from None
    perturbation = next((d.params["model"] for d in spec.dispersions
                         if d.distribution == PROCESS_DISTRIBUTION), None)
    return replace(base, case=new_case, entry=given, imu_channels=channels, aoa=aoa,
                   density_scale=float(v["density_scale"]), fsw=fsw, fsw_values=fsw_values,
                   seed=spec.seed, run=run, density_perturbation=perturbation)


def campaign_schema() -> dict[str, Any]:
    """A campaign file's keys, for the configs reference (``docs/configs.md``): the
    top-level keys, the ``[run]`` keys, each distribution's keys and the dispersable
    quantities (name -> (unit family, column unit, per channel))."""
    return {"top": sorted(_TOP_KEYS), "run": sorted(_RUN_KEYS),
            "distributions": {k: sorted(v) for k, v in _DIST_KEYS.items()},
            "quantities": dict(QUANTITIES), "perturbation": sorted(_GP_KEYS)}

"""When a design is refused, what would qualify (issue 30, item 1).

Two answers, both from the simulator:

1. **The nominal's window** (:func:`nominal_window`). The undispersed baseline is flown
   without the parachute past the box's floor, and every state after its deceleration
   peak is judged against every limit of the box. The states inside all of them are the
   window a deploy can hit. If there are none, the box is infeasible before any
   dispersion: no trigger can qualify it, and the answer names where the nominal meets
   each limit (a ceiling from when on, a floor until when).
2. **Alternatives** (:func:`alternatives`). Each of the mission's own knobs is moved
   alone, the others held at the mission's values, towards the side that relaxes it:
   the altitude floor down, the Mach and dynamic-pressure ceilings up, the flight-path
   angle's and the entry speed's 1-sigma down. The boundary is bisected on the design
   (:func:`sim.campaign.design.design`, which flies the corridor's truth and applies
   every rule) over ``STEPS`` halvings of the span from the mission's value to the far
   end (:data:`FAR`), rounded to ``DIGITS`` significant digits on the relaxed side, and the
   rounded value is then verified as a qualification is: designed, and the designed set
   flown through the corridor by the campaign kernel, every 3-sigma margin >= 0 and
   P(success) >= both tails' share. Only a verified value is an alternative; a knob that
   does not qualify even at its far end is reported as such.

The search flies ``(1 + STEPS) x knobs`` designs and one verification per knob found: at
1,000 runs, about 5 s a design on 2 cores (``docs/mission_design.md``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sim.campaign.design import (
    BACKUPS,
    DesignInfeasibleError,
    deploy_conditions,
    design,
    fly_truth,
    verification_problems,
    verify_designed,
)
from sim.campaign.spec import CampaignSpec
from sim.config import ConfigError
from sim.jit import compile_function
from sim.physics.heating import hyperflo_reference

#: Halvings of the span from the mission's value to the far end (1/64 of it).
STEPS = 6
#: Significant digits of a reported value (rounded on the relaxed side).
DIGITS = 3
#: The far end of each knob's search, as a factor of the mission's value.
FAR = {"down": 1.0 / 20.0, "up": 2.0}
#: Extra verifications, each a quarter of the way further to the far end, when the
#: rounded boundary designs but does not verify.
RETRIES = 2

#: Loads the mission's campaign with extra ``--set`` settings and, optionally, a
#: flight-software parameter file.
Loader = Callable[[list[str], "Path | None"], CampaignSpec]


@dataclass(frozen=True)
class Knob:
    """One of the mission's knobs a refused design is searched over.

    Attributes
    ----------
    key : str
        Its ``--set`` key (``qualification.min_altitude_km``,
        ``dispersions.entry_flight_path_angle_deg.std``).
    label : str
        What the answer calls it.
    direction : str
        ``"down"`` or ``"up"``: the side that relaxes it.
    current : float
        The mission's value, in the key's unit.
    unit : str
        The key's unit, as printed.
    shown_factor : float
        The printed value over the set value (3 for a 1-sigma printed as 3-sigma).
    """

    key: str
    label: str
    direction: str
    current: float
    unit: str
    shown_factor: float = 1.0
    #: the far end of the search (default: ``current`` x :data:`FAR` of the direction)
    far: float | None = None

    def value_at(self, t: float) -> float:
        """The value a fraction ``t`` of the way from the mission's to the far end."""
        far = self.current * FAR[self.direction] if self.far is None else self.far
        return (1.0 - t) * self.current + t * far  # exactly each end at t = 0 and 1

    def rounded(self, value: float) -> float:
        """``value`` to :data:`DIGITS` significant digits, on the relaxed side."""
        if value == 0.0 or not math.isfinite(value):
            return value
        step = 10.0 ** (math.floor(math.log10(abs(value))) - DIGITS + 1)
        n = value / step
        # a boundary within rounding error of a step is that step
        n = math.floor(n + 1e-9) if self.direction == "down" else math.ceil(n - 1e-9)
        return float(f"{n * step:.{DIGITS}g}")

    def phrase(self, value: float) -> str:
        """``"altitude floor <= 3.4 km"``: the relaxed side's comparison, printed."""
        op = "<=" if self.direction == "down" else ">="
        return f"{self.label} {op} {number(value * self.shown_factor)} {self.unit}".strip()


def number(x: float, digits: int = DIGITS) -> str:
    """``x`` to ``digits`` significant digits, positional (``1500``, ``0.0667``), never
    an exponent or a negative zero."""
    text = np.format_float_positional(float(x), precision=digits, unique=False,
                                      fractional=False, trim="-")
    return "0" if float(text) == 0.0 else text


def knobs(spec: CampaignSpec) -> list[Knob]:
    """The mission's knobs: the box's floor and two ceilings, and the 1-sigma of each
    normally dispersed entry angle or speed (a uniform or fixed one has no sigma)."""
    box = spec.baseline.qualification
    out = [Knob("qualification.min_altitude_km", "altitude floor", "down",
                box.min_altitude_above_ground_m / 1000.0, "km"),
           Knob("qualification.max_mach", "Mach ceiling", "up", box.max_mach, ""),
           Knob("qualification.max_dynamic_pressure_pa", "dynamic-pressure ceiling", "up",
                box.max_dynamic_pressure_pa, "Pa")]
    table = spec.document["campaign"].get("dispersions", {})
    units = {"deg": "deg", "rad": "rad", "mps": "m/s", "fps": "ft/s", "kmps": "km/s"}
    for d in spec.dispersions:
        if d.quantity not in ("entry_flight_path_angle", "entry_velocity"):
            continue
        raw = table.get(d.key)
        if d.distribution not in ("normal", "truncated_normal") or not isinstance(raw, dict):
            continue
        std = float(raw["std"])
        if std > 0.0:
            what = ("flight-path angle" if d.quantity == "entry_flight_path_angle"
                    else "entry speed")
            out.append(Knob(f"dispersions.{d.key}.std", f"{what} 3-sigma", "down", std,
                            units.get(d.key.rpartition("_")[2], ""), shown_factor=3.0))
    return out


def designs(spec: CampaignSpec, backups: tuple[str, ...] = tuple(BACKUPS)
            ) -> tuple[bool, Any]:
    """(True, the design) if :func:`design` finds a set among ``backups``, else
    (False, why)."""
    try:
        return True, design(spec, backups)
    except (DesignInfeasibleError, ConfigError) as exc:
        return False, exc


def qualification(load: Loader, settings: list[str],
                  backups: tuple[str, ...] = tuple(BACKUPS)) -> dict[str, Any]:
    """The mission with ``settings`` designed (among ``backups``) and verified as ``fsw
    design`` qualifies a set: ``qualified``, and the verification's ``margins``,
    ``success_probability`` and ``binding_limit`` or the design's refusal (``problems``)."""
    try:
        spec = load(settings, None)
    except ConfigError as exc:
        return {"qualified": False, "problems": list(exc.problems)}
    ok, d = designs(spec, backups)
    if not ok:
        problems = list(getattr(d, "problems", [str(d)]))
        return {"qualified": False, "binding_limit": getattr(d, "binding", ""),
                "problems": problems}
    check = verify_designed(d, spec.name, lambda path: load(settings, path))
    check.pop("table")
    binding, problems = verification_problems(check)
    return {"qualified": not problems, "binding_limit": binding, "problems": problems,
            "backup": d.parameters.get("backup_kind"),
            "success_probability": check["success_probability"],
            "success_interval_95": check["success_interval_95"],
            "margins": check["margins"], "deploy_reasons": check["deploy_reasons"]}


def search_knob(knob: Knob, load: Loader, progress: Callable[[str], None] | None = None,
                backups: tuple[str, ...] = tuple(BACKUPS),
                settings: Callable[[float], list[str]] | None = None) -> dict[str, Any]:
    """The relaxed value of ``knob`` nearest the mission's that qualifies, verified
    (module docstring): ``{"set", "value", "qualified": True, ...}``, or
    ``{"set", "qualified": False, "searched_to", "why"}`` if even the far end does not.
    ``settings`` gives a value's ``--set`` items (default ``KEY=value``)."""
    def items(value: float) -> list[str]:
        return settings(value) if settings is not None else [f"{knob.key}={value!r}"]

    def designs_at(value: float) -> bool:
        return designs(load(items(value), None), backups)[0]

    far = knob.value_at(1.0)
    if not designs_at(far):
        return {"set": knob.key, "qualified": False, "searched_to": far,
                "why": f"no design even at {knob.phrase(far)}, holding the rest of the "
                       "mission as it is"}
    lo, hi = 0.0, 1.0  # t: the mission's value fails, the far end designs
    for _ in range(STEPS):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if designs_at(knob.value_at(mid)) else (mid, hi)
    t = hi
    for attempt in range(1 + RETRIES):
        value = knob.rounded(knob.value_at(t))
        if progress is not None:
            progress(f"verifying {knob.key}={value:g}")
        result = qualification(load, items(value), backups)
        if result["qualified"]:
            return {"set": knob.key, "value": value, "qualified": True,
                    "label": knob.label, "mission_value": knob.current,
                    "shown": knob.phrase(value), **{k: v for k, v in result.items()
                                                    if k != "qualified"}}
        if attempt < RETRIES:
            t += 0.25 * (1.0 - t)
    return {"set": knob.key, "qualified": False, "searched_to": far,
            "why": f"the design's boundary near {knob.phrase(knob.value_at(hi))} does not "
                   f"verify in the closed loop: {'; '.join(result['problems'])}"}


def alternatives(spec: CampaignSpec, load: Loader,
                 progress: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
    """Every knob's search (:func:`search_knob`), in :func:`knobs`' order."""
    out = []
    for knob in knobs(spec):
        if progress is not None:
            progress(f"searching {knob.key} from {knob.current:g}")
        out.append(search_knob(knob, load, progress))
    return out


#: The widest flight-path-angle 3-sigma ``compare_backups`` searches up to, as a factor of
#: the mission's.
WIDEST_FACTOR = 8.0


def corridor_settings(spec: CampaignSpec, key: str) -> Callable[[float], list[str]]:
    """The ``--set`` items that give a normal or truncated-normal dispersion ``key`` the
    1-sigma ``std``: a truncated one's bounds widened to at least 4.5 sigma about its mean
    (never narrowed), so that the corridor widens with its sigma."""
    raw = spec.document["campaign"]["dispersions"][key]
    mean = float(raw["mean"])
    half = (max(abs(float(raw["low"]) - mean), abs(float(raw["high"]) - mean))
            if raw.get("distribution") == "truncated_normal" else None)

    def items(std: float) -> list[str]:
        out = [f"dispersions.{key}.std={std!r}"]
        if half is not None:
            h = max(half, 4.5 * std)
            out += [f"dispersions.{key}.low={mean - h!r}", f"dispersions.{key}.high={mean + h!r}"]
        return out

    return items


def compare_backups(spec: CampaignSpec, load: Loader,
                    progress: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
    """Each backup choice alone (:data:`sim.campaign.design.BACKUPS`): whether the mission
    qualifies with it (designed and verified), its margins, and the widest flight-path-angle
    3-sigma it qualifies (bisected up to :data:`WIDEST_FACTOR` x the mission's when the
    mission qualifies, down as :func:`search_knob` does when it does not; verified), with
    the same runs and seed."""
    fpa = next((k for k in knobs(spec) if k.key.startswith("dispersions.")
                and "flight_path_angle" in k.key), None)
    out = []
    for backup in BACKUPS:
        if progress is not None:
            progress(f"comparing backup {backup}")
        here = qualification(load, [], (backup,))
        row: dict[str, Any] = {"backup": backup, "qualified": here["qualified"],
                               "margins": here.get("margins"),
                               "success_probability": here.get("success_probability"),
                               "problems": here.get("problems", [])}
        if fpa is None:
            row.update(widest_flight_path_angle_3sigma_deg=None,
                       widest={"why": "the mission disperses no flight-path angle normally"})
            out.append(row)
            continue
        items = corridor_settings(spec, fpa.key.split(".")[1])
        if here["qualified"]:
            wide = dataclasses.replace(fpa, current=WIDEST_FACTOR * fpa.current,
                                       far=fpa.current)
            if designs(load(items(wide.current), None), (backup,))[0] and qualification(
                    load, items(wide.current), (backup,))["qualified"]:
                found = {"set": fpa.key, "value": wide.current, "qualified": True,
                         "at_search_limit": True}
            else:
                found = search_knob(wide, load, progress, (backup,), items)
        else:
            found = search_knob(fpa, load, progress, (backup,), items)
        row["widest"] = {k: v for k, v in found.items() if k != "margins"}
        row["widest_flight_path_angle_3sigma_deg"] = (
            3.0 * found["value"] if found.get("qualified") else None)
        out.append(row)
    return out


def nominal_window(spec: CampaignSpec) -> dict[str, Any]:
    """Where the undispersed baseline's post-peak states are inside the box.

    Returns
    -------
    dict
        ``inside`` (some state is inside every limit), ``window`` (its first and last
        such state: ``from_s``, ``to_s``, ``duration_s``, ``from_altitude_m``,
        ``to_altitude_m``; None if empty), and ``limits``: per limit, ``limit``, and for a
        ceiling ``met_from_s`` and ``altitude_m`` there, for a floor ``met_until_s`` and
        ``altitude_m`` there (None if the nominal never meets it after the peak).
    """
    sc = spec.baseline
    box = sc.qualification
    open_floor = dataclasses.replace(box, min_altitude_m=0.0)
    run = fly_truth(dataclasses.replace(sc, qualification=open_floor))
    k = run.peak_index
    t = run.time_s[k:]
    v, gamma, h = (np.ascontiguousarray(run.states[k:, i]) for i in range(3))
    params, tables = run.plant
    mach, q, heat = compile_function(deploy_conditions)(
        v, gamma, h, params, tables, box.heating_exponent, hyperflo_reference())
    values = {"dynamic_pressure_pa": q, "mach": mach, "heating_ratio": heat, "altitude_m": h}
    inside = np.ones(t.size, dtype=bool)
    limits: dict[str, Any] = {}
    for lim in box.limits:
        limit = box.limit_value(lim)
        ok = np.asarray(lim.passes(values[lim.quantity], limit), dtype=bool)
        inside &= ok
        idx = np.flatnonzero(ok)
        if lim.direction == "max":
            at = int(idx[0]) if idx.size else None
            limits[lim.name] = {"limit": limit, "met_from_s": None if at is None
                                else float(t[at]),
                                "altitude_m": None if at is None else float(h[at])}
        else:
            at = int(idx[-1]) if idx.size else None
            limits[lim.name] = {"limit": limit, "met_until_s": None if at is None
                                else float(t[at]),
                                "altitude_m": None if at is None else float(h[at])}
    where = np.flatnonzero(inside)
    window = None if not where.size else {
        "from_s": float(t[where[0]]), "to_s": float(t[where[-1]]),
        "duration_s": float(t[where[-1]] - t[where[0]]),
        "from_altitude_m": float(h[where[0]]), "to_altitude_m": float(h[where[-1]])}
    return {"inside": bool(where.size), "window": window, "limits": limits}


def window_text(w: dict[str, Any]) -> str:
    """The nominal window in words: each limit where the nominal meets it, then the
    window (or that there is none)."""
    parts = []
    for name, m in w["limits"].items():
        ceiling = "met_from_s" in m
        at = m["met_from_s"] if ceiling else m["met_until_s"]
        op = "<=" if ceiling else ">="
        if at is None:
            parts.append(f"{name} {op} {number(m['limit'], 4)} never after the peak")
        else:
            parts.append(f"{name} {op} {number(m['limit'], 4)} "
                         f"{'from' if ceiling else 'until'} {at:.1f} s ({_km(m['altitude_m'])})")
    win = w["window"]
    if win is None:
        head = ("the box is infeasible even for the nominal entry: no state after the peak "
                "is inside every limit")
    else:
        head = (f"the nominal entry is inside the box for {win['duration_s']:.1f} s, from "
                f"{win['from_s']:.1f} s ({_km(win['from_altitude_m'])}) to "
                f"{win['to_s']:.1f} s ({_km(win['to_altitude_m'])})")
    return f"{head}: " + "; ".join(parts)


def _km(altitude_m: float) -> str:
    return f"{round(altitude_m / 1000.0, 2) + 0.0:.2f} km"

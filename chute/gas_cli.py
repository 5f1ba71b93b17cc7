"""``chute cone`` and ``chute mhd``: the gas-physics notes from the command line."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from chute.contract import EXIT_OK, finite, float_list, plot_target, print_json
from sim.config import ConfigError

# ------------------------------------------------------------------ cone


def _cmd_cone(args: argparse.Namespace) -> int:
    from sim.gas.cone import DetachedShockError, free_stream, perfect_counterpart, solve_cone
    from sim.gas.lighthill import PerfectGas, load_gas
    from sim.physics.atmosphere import load_atmosphere
    from sim.units import FT_M

    problems: list[str] = []
    plot = plot_target(args.plot, problems)
    if args.mach <= 1.0:
        problems.append(f"--mach = {args.mach:g}: the free stream must be supersonic (> 1)")
    if args.gamma is not None and args.gas != "perfect":
        problems.append("--gamma applies to --gas perfect only")
    given = (args.pressure_pa is not None, args.temperature_k is not None)
    if args.altitude_ft is not None and any(given):
        problems.append("give --altitude-ft or --pressure-pa with --temperature-k, not both")
    if any(given) and not all(given):
        problems.append("--pressure-pa and --temperature-k go together")
    for name, v in (("--pressure-pa", args.pressure_pa), ("--temperature-k", args.temperature_k)):
        if v is not None and v <= 0.0:
            problems.append(f"{name} = {v:g} must be positive")
    if not args.half_angle_deg:
        problems.append("--half-angle-deg: give at least one half-angle")
    for a in args.half_angle_deg:
        if not 0.0 < a < 89.0:
            problems.append(f"--half-angle-deg {a:g} is out of range; allowed (0, 89) deg")
    gas = None
    try:
        gas = (PerfectGas("perfect", args.gamma or 1.4, 287.05) if args.gas == "perfect"
               else load_gas(args.gas))
    except ConfigError as exc:  # a gamma outside (1, 5/3] included
        problems.extend(f"--{p}" if p.startswith("gamma") else p for p in exc.problems)
    if all(given):
        p_pa, t_k, where = args.pressure_pa, args.temperature_k, "given p and T"
    else:
        alt_ft = 100_000.0 if args.altitude_ft is None else args.altitude_ft
        atm = load_atmosphere("us1962")
        try:
            atm.check_altitude(alt_ft * FT_M, "--altitude-ft")
        except ConfigError as exc:
            problems.extend(exc.problems)
            alt_ft = 100_000.0
        _rho, p_pa, t_k, _a = atm.state(alt_ft * FT_M)
        where = f"US 1962 at {alt_ft:g} ft"
    if problems or gas is None:
        raise ConfigError(problems)
    if isinstance(gas, PerfectGas):
        gas = gas.with_reference(t_k, p_pa / (gas.gas_constant_j_kgk * t_k))
        c = math.sqrt(gas.gamma * gas.gas_constant_j_kgk * t_k)
        mach_note = f"Mach with gamma = {gas.gamma:g}"
    else:
        # the undissociated ideal dissociating gas has gamma = 4/3 (Lighthill)
        c = math.sqrt(4.0 / 3.0 * gas.gas_constant_j_kgk * t_k)
        mach_note = "Mach with the undissociated gas's gamma = 4/3"
    free = free_stream(gas, p_pa, t_k, args.mach * c)
    compare = [] if args.gas == "perfect" else [("_frozen", 4.0 / 3.0), ("_perfect", 1.4)]
    rows = []
    for a in args.half_angle_deg:
        row: dict[str, Any] = {"half_angle_deg": a}
        try:
            row.update(solve_cone(free, math.radians(a)).as_dict())
        except DetachedShockError as exc:
            raise ConfigError(str(exc)) from None
        for suffix, gamma in compare:
            try:
                row.update(solve_cone(perfect_counterpart(free, gamma),
                                      math.radians(a)).as_dict(suffix))
            except DetachedShockError as exc:
                row["detached" + suffix] = str(exc)
        rows.append(row)
    if plot is not None:
        _cone_plot(rows, plot, args, where)
    if args.json:
        print_json({"gas": args.gas, "mach": args.mach, "velocity_mps": args.mach * c,
                    "pressure_pa": p_pa, "temperature_k": t_k, "free_stream": where,
                    "mach_definition": mach_note, "results": rows})
        return EXIT_OK
    print(f"cone flow: {args.gas}, M = {args.mach:g} ({mach_note}), V = {args.mach * c:.1f} "
          f"m/s, {where}: p = {p_pa:.2f} Pa, T = {t_k:.3f} K")
    head = ("angle", "shock", "Cp", "p_c/p", "T_c K", "rho_c/rho", "alpha_c", "M_eq", "M_fr",
            "p_s/p", "T_s K", "rho_s/rho", "alpha_s")
    print("  " + " ".join(f"{h:>10}" for h in head))
    for r in rows:
        for suffix, label in (("", args.gas), *(((s, s[1:]) for s, _ in compare))):
            if "cp" + suffix not in r:
                print(f"  {label:>10} {r.get('detached' + suffix, '')}")
                continue
            vals = [r["half_angle_deg"], r["shock_angle_deg" + suffix], r["cp" + suffix],
                    r["pressure_ratio" + suffix], r["surface_temperature_k" + suffix],
                    r["density_ratio" + suffix], r["alpha_surface" + suffix],
                    r["surface_mach_equilibrium" + suffix], r["surface_mach_frozen" + suffix],
                    r["shock_pressure_ratio" + suffix], r["shock_temperature_k" + suffix],
                    r["shock_density_ratio" + suffix], r["alpha_shock" + suffix]]
            print(f"  {label:>10} " + " ".join(f"{v:>10.5g}" for v in vals[1:])
                  + f"   ({vals[0]:g} deg)")
            for w in r["warnings" + suffix]:
                print(f"  {'':>10} warning: {w}")
    return EXIT_OK


def _cone_plot(rows: list[dict[str, Any]], path: Path, args: argparse.Namespace,
               where: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sim.studies.paper import save_figure_atomic

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    a = [r["half_angle_deg"] for r in rows]
    for suffix, style in (("", "k-o"), ("_frozen", "b--s"), ("_perfect", "r:^")):
        if all("cp" + suffix in r for r in rows):
            label = args.gas if not suffix else suffix[1:]
            ax1.plot(a, [r["cp" + suffix] for r in rows], style, label=label)
            ax2.plot(a, [r["shock_angle_deg" + suffix] for r in rows], style, label=label)
    ax1.set_xlabel("cone half-angle, deg")
    ax1.set_ylabel("surface pressure coefficient Cp")
    ax2.set_xlabel("cone half-angle, deg")
    ax2.set_ylabel("shock angle, deg")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{args.gas}, M = {args.mach:g}, {where}", fontsize=9)
    try:
        save_figure_atomic(fig, path)
    except OSError as exc:
        raise ConfigError(f"--plot {path}: cannot write: {exc.strerror or exc}") from None
    finally:
        plt.close(fig)


# ------------------------------------------------------------------- mhd


def _cmd_mhd(args: argparse.Namespace) -> int:
    from sim.gas import magnetic as mg

    problems: list[str] = []
    plot = plot_target(args.plot, problems)
    if not 0.0 < args.eps <= mg.MAX_EPS:
        problems.append(f"--eps = {args.eps:g} must be positive and at most {mg.MAX_EPS:g} "
                        "(eps = eta / (A delta^2))")
    if not args.times:
        problems.append("--times: give at least one time")
    for t in args.times:
        if not 0.0 <= t <= mg.MAX_TIME:
            problems.append(f"--times {t:g}: times must be >= 0 and at most {mg.MAX_TIME:g} "
                            "(units 1/A: past it the closed forms leave double precision)")
    if args.clark and args.profile != "odd":
        problems.append("--clark is Clark's case: the odd profile (Eq 7) with the flow reversed; "
                        "use --profile odd")
    if problems:
        raise ConfigError(problems)
    prof = mg.Profile(args.profile)
    points = args.x or [0.0, 0.5, 1.0, 2.0, 3.0]
    rows = []
    for t in args.times:
        row: dict[str, Any] = {
            "t": t, "lambda": mg.lam(t, args.eps, args.clark),
            "energy": mg.energy(prof, t, args.eps, args.clark),
            "dissipation": mg.dissipation(prof, t, args.eps, args.clark),
            "field": {f"{x:g}": float(mg.field(prof, x, t, args.eps, args.clark))
                      for x in points},
        }
        if args.clark:
            bound = mg.clark_growth_bound(t, args.eps) if args.eps < 1.0 else None
            row["growth_threshold_x"] = None
            row["clark_growth_bound_y2"] = bound
        else:
            row["growth_threshold_x"] = mg.growth_threshold_x(prof, t, args.eps)
        rows.append(row)
    extra: dict[str, Any] = {}
    if args.clark:
        extra["t_e"] = mg.clark_t_e(args.eps) if args.eps < 2.0 / 3.0 else None
        extra["t_e_note"] = ("t_E = (1/2A) ln{2(1-eps)/eps}" if args.eps < 2.0 / 3.0 else
                             "no t_E: it needs eps < 2/3")
    if plot is not None:
        _mhd_plot(prof, args, plot)
    if args.json:
        print_json({"profile": args.profile, "eps": args.eps, "clark": args.clark,
                    "units": "A = delta = h0 = 1", "times": rows, **extra})
        return EXIT_OK
    case = "Clark's reversed flow (A -> -A)" if args.clark else "stagnation flow"
    print(f"magnetic field, profile {args.profile}, eps = {args.eps:g}, {case}; "
          "units A = delta = h0 = 1")
    print(f"  {'t':>8} {'lambda':>10} {'E':>12} {'D':>12} {'x_grow':>10}  H at x = "
          + ", ".join(f"{x:g}" for x in points))
    for r in rows:
        g = r["growth_threshold_x"]
        print(f"  {r['t']:>8g} {r['lambda']:>10.6g} {r['energy']:>12.6g} "
              f"{r['dissipation']:>12.6g} {('-' if g is None else f'{g:.6g}'):>10}  "
              + ", ".join(f"{v:.6g}" for v in r["field"].values()))
    if args.clark:
        print(f"  {extra['t_e_note']}" + (f" = {extra['t_e']:.6g}" if extra["t_e"] else ""))
    return EXIT_OK


def _mhd_plot(prof: Any, args: argparse.Namespace, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from sim.gas import magnetic as mg
    from sim.studies.paper import save_figure_atomic

    fig, ax = plt.subplots(figsize=(7, 4))
    x = np.linspace(-6, 6, 601)
    for t in args.times:
        ax.plot(x, mg.field(prof, x, t, args.eps, args.clark), label=f"t = {t:g}")
    ax.set_xlabel("x / delta")
    ax.set_ylabel("H / h0")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"profile {args.profile}, eps = {args.eps:g}"
                 + (", Clark's reversed flow" if args.clark else ""), fontsize=9)
    try:
        save_figure_atomic(fig, path)
    except OSError as exc:
        raise ConfigError(f"--plot {path}: cannot write: {exc.strerror or exc}") from None
    finally:
        plt.close(fig)


def add_parsers(sub: Any) -> None:
    """``cone`` and ``mhd`` on the top-level subparsers."""
    cn = sub.add_parser("cone", help="equilibrium flow of an ideal dissociating gas over a cone")
    cn.add_argument("--gas", default="oxygen", help="oxygen, nitrogen (configs/gases) or perfect")
    cn.add_argument("--gamma", type=finite("--gamma"), help="perfect gas: gamma (default 1.4)")
    cn.add_argument("--mach", type=finite("--mach"), default=26.24)
    cn.add_argument("--altitude-ft", type=finite("--altitude-ft"),
                    help="free stream from US 1962 (default 100,000 ft)")
    cn.add_argument("--pressure-pa", type=finite("--pressure-pa"))
    cn.add_argument("--temperature-k", type=finite("--temperature-k"))
    cn.add_argument("--half-angle-deg", type=float_list("--half-angle-deg"),
                    default=[10.0, 20.0, 30.0, 40.0, 50.0, 60.0])
    cn.add_argument("--json", action="store_true")
    cn.add_argument("--plot", metavar="FILE.png")
    cn.set_defaults(func=_cmd_cone)

    mh = sub.add_parser("mhd", help="magnetic field in a stagnation-point flow (first note)")
    mh.add_argument("--profile", choices=("gaussian", "odd", "even"), required=True)
    mh.add_argument("--eps", type=finite("--eps"), required=True,
                    help="eps = eta / (A delta^2)")
    mh.add_argument("--times", type=float_list("--times"), required=True)
    mh.add_argument("--x", type=float_list("--x"), help="points for H (default 0,0.5,1,2,3)")
    mh.add_argument("--clark", action="store_true", help="Clark's reversed flow (A -> -A)")
    mh.add_argument("--json", action="store_true")
    mh.add_argument("--plot", metavar="FILE.png")
    mh.set_defaults(func=_cmd_mhd)

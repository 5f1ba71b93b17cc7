"""The lean per-trajectory script a campaign engine must beat (issue 13's baseline).

What an engineer would write in an afternoon, without this project: per
trajectory, ``scipy.integrate.solve_ivp`` (DOP853) of the planar 3-DOF over a
sphere with inverse-square gravity and a Kaplan two-layer atmosphere, written
as plain ``math`` in one Python function, stopped by a terminal event once
V < 0.08 V_E; then the 12% rule applied in numpy to 100 Hz samples of the
dense output (the first post-peak sample at or below 0.12 x the sampled peak).
No IMU, no flight software, one core. It flies the kaplan-demo corridor: the
same drawn entry angle, velocity, m/(C_D A), L/D, atmosphere and density scale
as the campaign's run i.

Only the atmosphere's and planet's numbers come from the project (so both fly
the same air); the dynamics are its own. :func:`lean_rate` is used by
``benchmarks/campaign_throughput.py``; run alone it prints the rate::

    python benchmarks/lean_scipy.py [--runs 40]
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp


def lean_trajectory(v0: float, gamma0: float, h0: float, m_cda: float, ld: float,
                    atm: Any, density_scale: float, radius_m: float, g0: float,
                    rate_hz: float = 100.0) -> tuple[float, float]:
    """(velocity at the 12% crossing m/s, its time s) of one entry, or (nan, nan)."""
    kind = atm.kind
    ts, lapse, k, rhos = (atm.surface_temperature_k, atm.lapse_rate_k_per_m,
                          atm.polytropic_exponent, atm.surface_density_kg_m3)
    h_trop, rho_ref, beta = atm.tropopause_altitude_m, atm.reference_density_kg_m3, atm.beta_per_m
    if kind not in (0, 1):
        raise ValueError("the lean script knows exponential and two-layer atmospheres only")

    def density(h: float) -> float:
        if kind == 1 and h < h_trop:
            return density_scale * rhos * ((ts - lapse * h) / ts) ** (k - 1.0)
        return density_scale * rho_ref * math.exp(-beta * h)

    def f(_t: float, y: np.ndarray) -> list[float]:
        v, gam, h = y[0], y[1], y[2]
        r = radius_m + h
        g = g0 * (radius_m / r) ** 2
        d = 0.5 * density(h) * v * v / m_cda
        return [-d - g * math.sin(gam), (ld * d - (g - v * v / r) * math.cos(gam)) / v,
                v * math.sin(gam)]

    def slow(_t: float, y: np.ndarray) -> float:
        return y[0] - 0.08 * v0

    slow.terminal = True  # type: ignore[attr-defined]
    sol = solve_ivp(f, (0.0, 2000.0), [v0, gamma0, h0], method="DOP853", rtol=1e-8,
                    atol=[1e-5, 1e-9, 1e-5], dense_output=True, events=slow)
    t = np.arange(0.0, sol.t[-1], 1.0 / rate_hz)
    y = sol.sol(t)
    v, h = y[0], y[2]
    rho = np.where((h < h_trop) & (kind == 1),
                   density_scale * rhos * np.clip((ts - lapse * h) / ts, 1e-300, None) ** (k - 1),
                   density_scale * rho_ref * np.exp(-beta * h))
    decel = 0.5 * rho * v * v / m_cda
    pk = int(np.argmax(decel))
    after = np.nonzero(decel[pk:] <= 0.12 * decel[pk])[0]
    if after.size == 0:
        return math.nan, math.nan
    j = pk + int(after[0])
    return float(v[j]), float(t[j])


def corridor(spec: Any, n: int) -> list[dict[str, Any]]:
    """The first ``n`` runs' entry inputs of a campaign (its own draws)."""
    from sim.campaign.spec import run_scenario

    out = []
    for i in range(n):
        s = run_scenario(spec, i)
        c = s.case
        out.append(dict(v0=c.entry_velocity_mps, gamma0=c.entry_flight_path_angle_rad,
                        h0=c.entry_altitude_m, m_cda=c.vehicle.mass_over_area_kg_m2,
                        ld=c.vehicle.lift_to_drag, atm=c.atmosphere.model,
                        density_scale=s.density_scale, radius_m=c.atmosphere.planet.radius_m,
                        g0=c.atmosphere.planet.surface_gravity_mps2))
    return out


def lean_rate(spec: Any, n: int) -> tuple[float, list[tuple[float, float]]]:
    """Trajectories per second of the lean script over the corridor's first n runs."""
    runs = corridor(spec, n)
    t0 = time.perf_counter()
    out = [lean_trajectory(**r) for r in runs]
    return n / (time.perf_counter() - t0), out


def main() -> None:
    from sim.campaign.spec import load_campaign

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=40)
    args = ap.parse_args()
    rate, out = lean_rate(load_campaign("kaplan-demo", runs=args.runs), args.runs)
    print(f"lean solve_ivp script: {rate:.1f} trajectories/s on one core "
          f"(first: V12 = {out[0][0]:.1f} m/s at {out[0][1]:.2f} s)")


if __name__ == "__main__":
    main()

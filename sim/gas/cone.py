"""Supersonic flow over a sharp cone at zero incidence: the note's Taylor-Maccoll form.

Third note, Eqs 4-6 (omega the polar angle of a ray from the vertex, u and v
the velocity components along and across it, v < 0 between shock and cone,
sigma = ln rho, c the equilibrium sound speed)::

    d sigma/d omega = -v (u + v cot omega) / (v^2 - c^2)          Eq 4
    d v/d omega     =  c^2 (u + v cot omega) / (v^2 - c^2) - u     Eq 5
    d u/d omega     =  v                                          Eq 6

The flow between a straight shock and the cone is isentropic, so T follows
from Eq 8, d ln T = (phi / psi) d sigma, integrated as a fourth equation
rather than taken from the energy equation: total enthalpy
i + (u^2 + v^2)/2 is then a check on the solution, not an assumption
(:attr:`ConeSolution.enthalpy_error`). Integration starts just behind the
shock (:mod:`sim.gas.shock`) at omega = shock angle and stops where v = 0:
the cone surface. For a given cone half-angle the shock angle is found on the
weak (attached) branch, between the Mach angle and the shock angle of the
largest cone that keeps the shock attached (:func:`detachment_angle`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from sim.gas.lighthill import IONISATION_WARNING_K, GasModel, PerfectGas
from sim.gas.shock import GasState, ShockError, normal_shock

RTOL = 1e-11
ATOL = 1e-13
#: half-angles the solver accepts, deg (exclusive)
MIN_HALF_ANGLE_DEG = 0.0
MAX_HALF_ANGLE_DEG = 89.0


class DetachedShockError(ValueError):
    """The cone is too blunt for an attached shock at this free stream."""

    def __init__(self, half_angle_deg: float, max_half_angle_deg: float) -> None:
        self.half_angle_deg = half_angle_deg
        self.max_half_angle_deg = max_half_angle_deg
        super().__init__(
            f"half-angle {half_angle_deg:g} deg: the shock is detached; the largest cone with "
            f"an attached shock at this free stream has a half-angle of "
            f"{max_half_angle_deg:.3f} deg")


@dataclass(frozen=True)
class FreeStream:
    """The reduced free stream of one gas: state and speed."""

    gas: GasModel
    state: GasState
    velocity: float

    @property
    def total_enthalpy(self) -> float:
        """i + V^2/2, reduced."""
        return self.state.i + 0.5 * self.velocity ** 2

    @property
    def mach_angle_rad(self) -> float:
        """asin(c / V) with the frozen sound speed (= equilibrium in a cold stream)."""
        c = math.sqrt(self.gas.frozen_sound_speed_sq(self.state.sigma, self.state.t))
        return math.asin(c / self.velocity)


def free_stream(gas: GasModel, pressure_pa: float, temperature_k: float,
                velocity_mps: float) -> FreeStream:
    """The reduced free stream of ``gas`` at (p, T) moving at V.

    Raises
    ------
    ValueError
        Non-positive or non-finite p, T or V, or a subsonic stream.
    """
    for name, v in (("pressure_pa", pressure_pa), ("temperature_k", temperature_k),
                    ("velocity_mps", velocity_mps)):
        if not (math.isfinite(v) and v > 0.0):
            raise ValueError(f"free stream {name} = {v!r} must be positive and finite")
    t = temperature_k / gas.temperature_unit_k
    p = pressure_pa / gas.pressure_unit_pa
    # rho from p = rho T (1 + alpha(rho, T)): one fixed-point pass is exact to round-off
    # in a cold stream (alpha ~ 1e-53); iterate for generality
    sigma = math.log(p / t)
    for _ in range(50):
        new = math.log(p / (t * (1.0 + gas.alpha(sigma, t))))
        if abs(new - sigma) < 1e-15:
            break
        sigma = new
    state = GasState.of(gas, sigma, t)
    fs = FreeStream(gas, state, velocity_mps / gas.velocity_unit_mps)
    c2 = gas.frozen_sound_speed_sq(sigma, t)
    if not fs.velocity ** 2 > c2:
        raise ValueError(f"the free stream is not supersonic (Mach "
                         f"{fs.velocity / math.sqrt(c2):.4g})")
    return fs


@dataclass
class ConeSolution:
    """A solved cone flow (reduced values; see :meth:`as_dict` for SI)."""

    free: FreeStream
    shock_angle_rad: float
    cone_angle_rad: float
    behind_shock: GasState
    surface: GasState
    surface_speed: float
    enthalpy_error: float
    warnings: list[str] = field(default_factory=list)

    def as_dict(self, suffix: str = "") -> dict[str, float | list[str]]:
        """The issue's JSON keys (SI), with an optional key suffix."""
        g = self.free.gas
        fs = self.free.state
        q = 0.5 * math.exp(fs.sigma) * self.free.velocity ** 2
        s = self.surface
        b = self.behind_shock
        c_eq = math.sqrt(g.sound_speed_sq(s.sigma, s.t))
        c_fr = math.sqrt(g.frozen_sound_speed_sq(s.sigma, s.t))
        d: dict[str, float | list[str]] = {
            "shock_angle_deg": math.degrees(self.shock_angle_rad),
            "cp": (s.p - fs.p) / q,
            "pressure_ratio": s.p / fs.p,
            "surface_temperature_k": s.t * g.temperature_unit_k,
            "density_ratio": math.exp(s.sigma - fs.sigma),
            "alpha_surface": s.alpha,
            "surface_mach_equilibrium": self.surface_speed / c_eq,
            "surface_mach_frozen": self.surface_speed / c_fr,
            "shock_pressure_ratio": b.p / fs.p,
            "shock_temperature_k": b.t * g.temperature_unit_k,
            "shock_density_ratio": math.exp(b.sigma - fs.sigma),
            "alpha_shock": b.alpha,
            "enthalpy_error": self.enthalpy_error,
        }
        out: dict[str, float | list[str]] = {k + suffix: v for k, v in d.items()}
        out["warnings" + suffix] = list(self.warnings)
        return out


def _rhs(gas: GasModel):
    def f(omega: float, y: list[float]) -> list[float]:
        sigma, log_t, u, v = y
        t = math.exp(log_t)
        c2 = gas.sound_speed_sq(sigma, t)
        den = v * v - c2
        w = u + v / math.tan(omega)
        ds = -v * w / den
        return [ds, gas.dlogt_dsigma(sigma, t) * ds, v, c2 * w / den - u]

    return f


def _surface_event(_omega: float, y: list[float]) -> float:
    return y[3]


_surface_event.terminal = True  # type: ignore[attr-defined]
_surface_event.direction = 1  # type: ignore[attr-defined]


def integrate_from_shock(free: FreeStream, shock_angle_rad: float
                         ) -> tuple[ConeSolution, object]:
    """Integrate Eqs 4-6 (and Eq 8) from the shock at ``shock_angle_rad`` to v = 0.

    Returns the solution and the ``solve_ivp`` result (with dense output).
    """
    gas = free.gas
    vt = free.velocity * math.cos(shock_angle_rad)
    wn = free.velocity * math.sin(shock_angle_rad)
    jump = normal_shock(gas, free.state, wn)
    b = jump.downstream
    y0 = [b.sigma, math.log(b.t), vt, -jump.w2]
    sol = solve_ivp(_rhs(gas), (shock_angle_rad, 1e-6), y0, method="DOP853", rtol=RTOL,
                    atol=ATOL, events=_surface_event, dense_output=True)
    if sol.status != 1 or not sol.t_events[0].size:
        raise ShockError("the integration from the shock did not reach the cone surface")
    omega_c = float(sol.t_events[0][0])
    sigma, log_t, u, _v = sol.y_events[0][0]
    surface = GasState.of(gas, float(sigma), math.exp(float(log_t)))
    h0 = free.total_enthalpy
    err = abs(surface.i + 0.5 * float(u) ** 2 - h0)
    # along the whole ray fan, from the dense output (not only at the solver's steps)
    for j in range(65):
        omega = shock_angle_rad + (omega_c - shock_angle_rad) * j / 64
        s_, lt_, u_, v_ = (float(x) for x in sol.sol(omega))
        err = max(err, abs(gas.enthalpy(s_, math.exp(lt_)) + 0.5 * (u_ * u_ + v_ * v_) - h0))
    err /= h0
    return ConeSolution(free, shock_angle_rad, omega_c, b, surface, float(u), err), sol


def _cone_angle(free: FreeStream, shock_angle_rad: float) -> float:
    try:
        return integrate_from_shock(free, shock_angle_rad)[0].cone_angle_rad
    except ShockError:
        return 0.0


def _weak_branch_limits(free: FreeStream) -> tuple[float, float, float]:
    """(lowest usable shock angle, shock angle of the largest cone, its half-angle), rad."""
    mu = free.mach_angle_rad
    c = math.sqrt(free.gas.frozen_sound_speed_sq(free.state.sigma, free.state.t))
    lo = math.asin(min(1.0, 1.0005 * c / free.velocity))  # normal Mach 1.0005
    res = minimize_scalar(lambda b: -_cone_angle(free, b), bounds=(max(lo, mu), math.pi / 2),
                          method="bounded", options={"xatol": 1e-10})
    return lo, float(res.x), -float(res.fun)


def detachment_angle(free: FreeStream) -> float:
    """The largest cone half-angle with an attached shock at this free stream, rad."""
    return _weak_branch_limits(free)[2]


def solve_cone(free: FreeStream, half_angle_rad: float) -> ConeSolution:
    """The attached (weak-branch) cone flow for a half-angle.

    Raises
    ------
    ValueError
        A half-angle outside (0, 89) deg.
    DetachedShockError
        Naming the largest half-angle with an attached shock.
    """
    deg = math.degrees(half_angle_rad)
    if not (math.isfinite(deg) and MIN_HALF_ANGLE_DEG < deg < MAX_HALF_ANGLE_DEG):
        raise ValueError(f"half-angle {deg!r} deg is out of range; allowed "
                         f"({MIN_HALF_ANGLE_DEG:g}, {MAX_HALF_ANGLE_DEG:g}) deg")
    lo, b_star, theta_max = _weak_branch_limits(free)
    if half_angle_rad > theta_max:
        raise DetachedShockError(deg, math.degrees(theta_max))
    theta_lo = _cone_angle(free, lo)
    if half_angle_rad <= theta_lo:
        raise ValueError(f"half-angle {deg:g} deg is below the solver's weakest shock "
                         f"(cone {math.degrees(theta_lo):.3g} deg)")
    beta = brentq(lambda b: _cone_angle(free, b) - half_angle_rad, lo, b_star, xtol=1e-13,
                  rtol=1e-15, maxiter=200)
    sol = integrate_from_shock(free, beta)[0]
    t_max = max(sol.surface.t, sol.behind_shock.t) * free.gas.temperature_unit_k
    if t_max > IONISATION_WARNING_K:
        sol.warnings.append(f"temperature {t_max:.0f} K exceeds {IONISATION_WARNING_K:.0f} K: "
                            "the model ignores ionisation")
    return sol


def perfect_counterpart(free: FreeStream, gamma: float) -> FreeStream:
    """The same flight condition (V, p, T, R) in a perfect gas of ``gamma``."""
    g = free.gas
    t_k = free.state.t * g.temperature_unit_k
    p_pa = free.state.p * g.pressure_unit_pa
    rho = p_pa / (g.gas_constant_j_kgk * t_k)
    gas = PerfectGas(f"perfect gamma={gamma:g}", gamma, g.gas_constant_j_kgk, t_k, rho)
    return free_stream(gas, p_pa, t_k, free.velocity * g.velocity_unit_mps)


def _perfect_free_stream(mach: float, gamma: float) -> FreeStream:
    """A perfect-gas free stream at Mach ``mach`` (Cp and p_c/p_inf depend on M, gamma only)."""
    t_k, p_pa, r = 250.0, 1000.0, 287.05
    gas = PerfectGas(f"gamma={gamma:g}", gamma, r, t_k, p_pa / (r * t_k))
    return free_stream(gas, p_pa, t_k, mach * math.sqrt(gamma * r * t_k))


def attachment_mach(half_angle_rad: float, gamma: float) -> float:
    """The lowest Mach number at which a cone of this half-angle keeps its shock attached."""
    def margin(mach: float) -> float:
        return detachment_angle(_perfect_free_stream(mach, gamma)) - half_angle_rad

    hi = 2.0
    while margin(hi) < 0.0:
        hi *= 2.0
        if hi > 1e3:
            raise ValueError("no attached shock at any Mach number for this half-angle")
    return brentq(margin, 1.0005, hi, xtol=1e-10)


_DRAG_CACHE: dict[tuple[float, float, float, float, int], tuple[list[float], list[float]]] = {}


def cone_drag_table(half_angle_rad: float, gamma: float, from_mach: float, to_mach: float,
                    points: int = 48) -> tuple[list[float], list[float]]:
    """Sharp-cone forebody pressure drag C_D(Mach) on the base area (base drag excluded).

    The pressure on a cone at zero incidence is uniform, so C_D = Cp_c. Machs
    are spaced geometrically (C_D changes fastest near the attachment Mach).
    """
    key = (half_angle_rad, gamma, from_mach, to_mach, points)
    if key not in _DRAG_CACHE:
        ratio = (to_mach / from_mach) ** (1.0 / (points - 1))
        machs = [from_mach * ratio ** j for j in range(points)]
        machs[-1] = to_mach
        cds = [float(solve_cone(_perfect_free_stream(m, gamma), half_angle_rad).as_dict()["cp"])
               for m in machs]
        _DRAG_CACHE[key] = (machs, cds)
    machs, cds = _DRAG_CACHE[key]
    return list(machs), list(cds)


def modified_newtonian_cp(half_angle_rad: float, gamma: float, mach: float) -> float:
    """Cp_max sin^2(theta): Cp_max behind a normal shock (Rayleigh pitot formula)."""
    m2 = mach * mach
    p02_p1 = ((gamma + 1.0) ** 2 * m2 / (4.0 * gamma * m2 - 2.0 * (gamma - 1.0))) ** (
        gamma / (gamma - 1.0)) * (1.0 - gamma + 2.0 * gamma * m2) / (gamma + 1.0)
    cp_max = (p02_p1 - 1.0) / (0.5 * gamma * m2)
    return cp_max * math.sin(half_angle_rad) ** 2

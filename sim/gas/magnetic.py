"""The magnetic field in a stagnation-point flow (first note), closed forms and a numerical check.

Flow u = A x, v = -A y (Eq 1, not printed); the field H(x, t) lies along y and
obeys (Eq 3) ``H_t + A x H_x = -A H + eta H_xx``. With psi = H e^{At},
s = x e^{-At} and tau = (eta / 2A)(1 - e^{-2At}) (the printed tau lacks the 2,
docs/reference.md section 6) it becomes psi_tau = psi_ss, so (Eq 5)::

    H(x, t) = (2 pi beta)^(-1/2) e^{-At} int H0(xi) exp(-(xi - x e^{-At})^2 / (2 beta)) dxi,
    beta = 2 tau = (eta / A)(1 - e^{-2At})

Everything here is in units A = delta = h0 = 1 (so eps = eta / (A delta^2) =
eta); ``reversed_flow`` is Clark's case, A -> -A (|A| = 1). With
lambda = 1 + beta = 1 + eps (1 - e^{-2At}), the three profiles of Eqs 6-8
give the closed forms of Eqs 9, 10 and the corrected Eq 11; each is
Q(x, t) exp(-a x^2) with a polynomial Q, so E = int H^2 and
D = 2 eta int H_x^2 follow exactly from Gaussian moments (:func:`energy`,
:func:`dissipation`), and dE/dt = -A E - D (Eq 4).

:func:`solve_numerically` is an independent solver of Eq 3 (method of lines,
fourth-order central differences, exact exponential in time) used by the
tests to check every closed form, E, D, the growth thresholds and t_E.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from enum import Enum

import numpy as np
from numpy.polynomial import polynomial as npoly
from scipy.integrate import quad
from scipy.optimize import brentq


class Profile(Enum):
    """Initial profiles (first note, Eqs 6-8), h0 = delta = 1."""

    GAUSSIAN = "gaussian"  # Eq 6: exp(-x^2/2)
    ODD = "odd"  # Eq 7: x exp(-x^2/2)
    EVEN = "even"  # Eq 8: x^2 exp(-x^2/2)


_DEGREE = {Profile.GAUSSIAN: 0, Profile.ODD: 1, Profile.EVEN: 2}


#: The latest time the closed forms are evaluated at, units 1/A. They hold e^{+-2At},
#: which leaves double precision past t = ln(DBL_MAX)/2 = 354.9, and the even profile's
#: growth threshold (a root where two terms of size e^{-3At} x^2 balance) stops being
#: resolvable in doubles past t ~ 140 at eps <= 1: 100 keeps a margin for every output.
MAX_TIME = 100.0
#: The largest eps the closed forms take (lambda ~ eps: the thresholds stay finite).
MAX_EPS = 1.0e20


def _check(eps: float, t: float | None = None) -> None:
    if not (math.isfinite(eps) and 0.0 < eps <= MAX_EPS):
        raise ValueError(f"eps = {eps!r} is out of range; allowed (0, {MAX_EPS:g}] "
                         "(eps = eta / (A delta^2))")
    if t is not None and not (math.isfinite(t) and 0.0 <= t <= MAX_TIME):
        raise ValueError(f"time t = {t!r} is out of range; allowed [0, {MAX_TIME:g}] "
                         "(units 1/A: past it the closed forms leave double precision)")


def _signed(reversed_flow: bool) -> float:
    return -1.0 if reversed_flow else 1.0


def beta(t: float, eps: float, reversed_flow: bool = False) -> float:
    """beta = (eta/A)(1 - e^{-2At}) of Eq 5 (>= 0 for either sign of A), units delta^2."""
    a = _signed(reversed_flow)
    return a * eps * (1.0 - math.exp(-2.0 * a * t))


def lam(t: float, eps: float, reversed_flow: bool = False) -> float:
    """lambda = 1 + eps (1 - e^{-2At}) (Eqs 9-11); 1 + eps (e^{2t} - 1) reversed."""
    _check(eps, t)
    return 1.0 + beta(t, eps, reversed_flow)


def _shape(profile: Profile, t: float, eps: float,
           reversed_flow: bool) -> tuple[np.ndarray, float]:
    """(coefficients of Q(x) in x, a) with H = Q(x) exp(-a x^2) at time t."""
    a_s = _signed(reversed_flow)
    lm = lam(t, eps, reversed_flow)
    e = math.exp(-a_s * t)  # s = x e
    gauss_a = e * e / (2.0 * lm)
    n = _DEGREE[profile]
    if n == 0:  # Eq 9
        q = np.array([e * lm ** -0.5])
    elif n == 1:  # Eq 10
        q = np.array([0.0, e * e * lm ** -1.5])
    else:  # corrected Eq 11: e^{-At} lambda^{-5/2} (s^2 + beta lambda)
        b = lm - 1.0
        q = np.array([e * lm ** -2.5 * b * lm, 0.0, e ** 3 * lm ** -2.5])
    return q, gauss_a


def field(profile: Profile, x: float | np.ndarray, t: float, eps: float,
          reversed_flow: bool = False) -> np.ndarray:
    """H(x, t) by the closed forms (Eqs 9, 10 and the corrected 11)."""
    q, a = _shape(profile, t, eps, reversed_flow)
    xx = np.asarray(x, dtype=float)
    return npoly.polyval(xx, q) * np.exp(-a * xx * xx)


def initial_profile(profile: Profile) -> Callable[[float], float]:
    """H0(x) of Eqs 6-8."""
    n = _DEGREE[profile]
    return lambda x: x ** n * math.exp(-0.5 * x * x)


def field_from_kernel(h0: Callable[[float], float], x: float, t: float, eps: float,
                      reversed_flow: bool = False) -> float:
    """H(x, t) for any initial profile by quadrature of the kernel of Eq 5."""
    _check(eps, t)
    if t == 0.0:
        return float(h0(x))
    a_s = _signed(reversed_flow)
    b = beta(t, eps, reversed_flow)
    s = x * math.exp(-a_s * t)
    if b < 1e-20:  # the kernel is narrower than a double resolves: its limit, a delta
        return math.exp(-a_s * t) * float(h0(s))
    width = math.sqrt(b)

    def integrand(xi: float) -> float:
        return h0(xi) * math.exp(-((xi - s) ** 2) / (2.0 * b))

    val, _ = quad(integrand, s - 40 * width, s + 40 * width, limit=400, epsabs=1e-15,
                  epsrel=1e-12, points=[0.0] if abs(s) < 40 * width else None)
    return math.exp(-a_s * t) * val / math.sqrt(2.0 * math.pi * b)


def _gauss_integral(coeffs: np.ndarray, b: float) -> float:
    """int Q(x) exp(-b x^2) dx over the line: sum of q_{2k} Gamma(k + 1/2) / b^(k + 1/2)."""
    total = 0.0
    for k in range(0, len(coeffs), 2):
        j = k // 2
        total += coeffs[k] * math.gamma(j + 0.5) / b ** (j + 0.5)
    return total


def energy(profile: Profile, t: float, eps: float, reversed_flow: bool = False) -> float:
    """E(t) = int H^2 dx, exact (Gaussian moments of the closed form)."""
    q, a = _shape(profile, t, eps, reversed_flow)
    return _gauss_integral(npoly.polymul(q, q), 2.0 * a)


def dissipation(profile: Profile, t: float, eps: float, reversed_flow: bool = False) -> float:
    """D(t) = 2 eta int H_x^2 dx, exact; H_x = (Q' - 2 a x Q) exp(-a x^2)."""
    q, a = _shape(profile, t, eps, reversed_flow)
    hx = npoly.polysub(npoly.polyder(q) if len(q) > 1 else np.array([0.0]),
                   npoly.polymul(np.array([0.0, 2.0 * a]), q))
    return 2.0 * eps * _gauss_integral(npoly.polymul(hx, hx), 2.0 * a)


def growth_rate(profile: Profile, x: float, t: float, eps: float,
                reversed_flow: bool = False) -> float:
    """H_t / H at (x, t), from Eq 3 and the closed form's exact derivatives."""
    q, a = _shape(profile, t, eps, reversed_flow)
    a_s = _signed(reversed_flow)
    g = np.exp(-a * x * x)
    h = npoly.polyval(x, q)
    d1 = npoly.polysub(npoly.polyder(q) if len(q) > 1 else np.array([0.0]),
                   npoly.polymul(np.array([0.0, 2.0 * a]), q))
    d2 = npoly.polysub(npoly.polyder(d1), npoly.polymul(np.array([0.0, 2.0 * a]), d1))
    ht = -a_s * x * npoly.polyval(x, d1) - a_s * h + eps * npoly.polyval(x, d2)
    return float(ht / h) if h != 0.0 else math.copysign(math.inf, float(ht * g))


def growth_threshold_x(profile: Profile, t: float, eps: float) -> float:
    """The |x| beyond which |H| grows at time t (A > 0): Eq 12's sqrt(lambda e^{2At}) for the
    Gaussian; for the other profiles the root of H_t / H = 0, solved to round-off."""
    lm = lam(t, eps)
    if profile is Profile.GAUSSIAN:
        return math.sqrt(lm * math.exp(2.0 * t))
    if profile is Profile.ODD:
        # d ln|H|/dt = -3 eps e^{-2t}/lambda - 2 + x^2 e^{-2t} (lambda + eps e^{-2t}) / lambda^2
        em = math.exp(-2.0 * t)
        return math.sqrt((2.0 + 3.0 * eps * em / lm) * lm * lm / (em * (lm + eps * em)))
    hi = 1.0
    while growth_rate(profile, hi, t, eps) < 0.0:
        hi *= 2.0
        if hi > 1e150:  # pragma: no cover - the threshold ~ sqrt(lambda) e^{At} < 1e150
            raise ValueError("no growth region found")
    lo = hi / 2.0 if hi > 1.0 else 1e-9
    while growth_rate(profile, lo, t, eps) > 0.0 and lo > 1e-9:
        lo /= 2.0
    return brentq(lambda x: growth_rate(profile, x, t, eps), lo, hi, xtol=1e-14, rtol=1e-15)


def clark_growth_bound(t: float, eps: float) -> float:
    """Clark's case (A -> -A, profile of Eq 7): d|H|/dt >= 0 where
    (y/delta)^2 <= eps + 2 (1 - eps) e^{-2At} - eps^2 (1 - eps)^{-1} e^{2At} (first note)."""
    _check(eps, t)
    if eps >= 1.0:
        raise ValueError(f"eps = {eps:g}: the bound needs eps < 1")
    return eps + 2.0 * (1.0 - eps) * math.exp(-2.0 * t) - eps * eps / (1.0 - eps) * math.exp(
        2.0 * t)


def clark_t_e(eps: float) -> float:
    """t_E = (1/2A) ln{2 (1 - eps) / eps}: after it |H| falls everywhere (valid for eps < 2/3)."""
    _check(eps)
    if not eps < 2.0 / 3.0:
        raise ValueError(f"eps = {eps:g}: t_E exists only for eps < 2/3 (at eps >= 2/3 the "
                         "field near y = 0 never grows)")
    return 0.5 * math.log(2.0 * (1.0 - eps) / eps)


# -------------------------------------------------------------- numerical


def _operator(x: np.ndarray, eps: float, reversed_flow: bool):
    """The sparse matrix of Eq 3's right-hand side, fourth-order central differences,
    H = 0 beyond the grid."""
    from scipy.sparse import diags

    n = x.size
    dx = float(x[1] - x[0])
    a_s = _signed(reversed_flow)
    # d/dx:   (-f2 + 8 f1 - 8 f-1 + f-2) / 12 dx
    # d2/dx2: (-f2 + 16 f1 - 30 f0 + 16 f-1 - f-2) / 12 dx^2
    c1 = {-2: 1.0, -1: -8.0, 1: 8.0, 2: -1.0}
    c2 = {-2: -1.0, -1: 16.0, 0: -30.0, 1: 16.0, 2: -1.0}
    bands = {}
    for k in range(-2, 3):
        band = np.zeros(n - abs(k))
        xs = x[max(0, -k): n - max(0, k)] if k else x
        if k in c1:
            band += -a_s * xs * c1[k] / (12.0 * dx)
        band += eps * c2[k] / (12.0 * dx * dx)
        if k == 0:
            band += -a_s
        bands[k] = band
    return diags([bands[k] for k in range(-2, 3)], list(range(-2, 3)), format="csr")


def solve_numerically(profile: Profile, eps: float, times: list[float],
                      reversed_flow: bool = False, half_width: float = 30.0,
                      points: int = 3001) -> tuple[np.ndarray, np.ndarray]:
    """H on a grid at each time, by Eq 3 alone (no use of the closed forms).

    Method of lines: fourth-order central differences on [-half_width,
    half_width] (H = 0 outside), and the exact exponential of the linear
    system in time (``scipy.sparse.linalg.expm_multiply``), so the only
    error is the spatial one, O(dx^4).

    Returns
    -------
    (x, H) with H of shape (len(times), points)
    """
    from scipy.sparse.linalg import expm_multiply

    _check(eps)
    x = np.linspace(-half_width, half_width, points)
    m = _operator(x, eps, reversed_flow)
    h0 = np.array([initial_profile(profile)(float(v)) for v in x])
    out = np.empty((len(times), points))
    for j, t in enumerate(times):
        _check(eps, t)
        out[j] = h0 if t == 0.0 else expm_multiply(m * t, h0)
    return x, out


def numerical_energy_dissipation(x: np.ndarray, h: np.ndarray, eps: float) -> tuple[float, float]:
    """E and D of a grid field: fourth-order derivative, Simpson's rule."""
    from scipy.integrate import simpson

    dx = float(x[1] - x[0])
    hp = np.pad(h, 2)
    hx = (-hp[4:] + 8 * hp[3:-1] - 8 * hp[1:-3] + hp[:-4]) / (12 * dx)
    return float(simpson(h * h, x=x)), float(2.0 * eps * simpson(hx * hx, x=x))


def numerical_rate(x: np.ndarray, h: np.ndarray, eps: float,
                   reversed_flow: bool = False) -> np.ndarray:
    """H_t on the grid from Eq 3's discrete right-hand side."""
    return _operator(x, eps, reversed_flow) @ h

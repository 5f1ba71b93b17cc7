"""Exact unit conversions between the paper's units and SI.

The code is SI inside. The 1965 note works in ft, slug, lbf, degrees Rankine
and millibar; these factors convert at the edges only (config loaders and
paper-reproduction output). Every factor is exact by definition except the
slug, which is derived exactly from the pound-mass and g0.

References: NIST SP 811 (2008), Appendix B; docs/reference.md section 1.
"""

from __future__ import annotations

import math

#: Standard gravity, m/s^2 (exact, CGPM 1901).
G0_MPS2 = 9.80665
#: International foot, m (exact, 1959 agreement).
FT_M = 0.3048
#: Avoirdupois pound-mass, kg (exact).
LBM_KG = 0.45359237
#: Pound-force, N (exact: lbm x g0).
LBF_N = LBM_KG * G0_MPS2
#: Slug, kg: the mass accelerated at 1 ft/s^2 by 1 lbf (exact: lbf / (ft/s^2)).
SLUG_KG = LBF_N / FT_M
#: Degree Rankine, K (exact).
RANKINE_K = 5.0 / 9.0
#: Millibar, Pa (exact).
MB_PA = 100.0
#: Standard gravity in ft/s^2 (exact, derived).
G0_FPS2 = G0_MPS2 / FT_M
#: Universal gas constant, J/(kmol K) (docs/reference.md section 1; CODATA 2018 8314.462618).
UNIVERSAL_GAS_CONSTANT_J_KMOLK = 8314.46

#: Derived compound factors.
SLUG_FT3_KG_M3 = SLUG_KG / FT_M**3
SLUG_FT2_KG_M2 = SLUG_KG / FT_M**2
LBF_FT2_PA = LBF_N / FT_M**2
PER_FT_PER_M = 1.0 / FT_M


def ft_to_m(value_ft: float) -> float:
    """Convert feet to metres (exact)."""
    return value_ft * FT_M


def m_to_ft(value_m: float) -> float:
    """Convert metres to feet (exact)."""
    return value_m / FT_M


def rankine_to_kelvin(value_r: float) -> float:
    """Convert degrees Rankine to kelvin (exact)."""
    return value_r * RANKINE_K


def kelvin_to_rankine(value_k: float) -> float:
    """Convert kelvin to degrees Rankine (exact)."""
    return value_k / RANKINE_K


def slug_ft3_to_kg_m3(value: float) -> float:
    """Convert density from slug/ft^3 to kg/m^3."""
    return value * SLUG_FT3_KG_M3


def kg_m3_to_slug_ft3(value: float) -> float:
    """Convert density from kg/m^3 to slug/ft^3."""
    return value / SLUG_FT3_KG_M3


def mb_to_pa(value_mb: float) -> float:
    """Convert millibar to pascal (exact)."""
    return value_mb * MB_PA


#: Unit families used by config keys: suffix -> factor to SI. A key in a config
#: file is ``<name>_<suffix>``; the suffix names the unit, so a value given in the
#: wrong unit cannot pass unnoticed (the Mars Climate Orbiter lesson, fault scenario F13).
UNIT_FAMILIES: dict[str, dict[str, float]] = {
    "length": {"m": 1.0, "km": 1000.0, "ft": FT_M},
    "velocity": {"mps": 1.0, "fps": FT_M},
    "acceleration": {"mps2": 1.0, "fps2": FT_M},
    "pressure": {"pa": 1.0, "mb": MB_PA, "psf": LBF_FT2_PA},
    "temperature": {"k": 1.0, "r": RANKINE_K},
    "density": {"kg_m3": 1.0, "slug_ft3": SLUG_FT3_KG_M3, "g_cm3": 1000.0},
    "mass_per_area": {"kg_m2": 1.0, "slug_ft2": SLUG_FT2_KG_M2},
    "inverse_length": {"per_m": 1.0, "per_ft": PER_FT_PER_M},
    "angle": {"deg": math.pi / 180.0, "rad": 1.0},
    "molar_mass": {"kg_kmol": 1.0},
    "specific_gas_constant": {"j_kgk": 1.0},
    "molar_gas_constant": {"j_kmolk": 1.0},
    "time": {"s": 1.0},
    "noise_density": {"mps2_rthz": 1.0, "ug_rthz": G0_MPS2 * 1e-6},
    "area": {"m2": 1.0, "ft2": FT_M * FT_M},
    "mass": {"kg": 1.0, "slug": SLUG_KG},
    "frequency": {"hz": 1.0},
    "angular_rate": {"rad_s": 1.0, "deg_s": math.pi / 180.0, "deg_day": math.pi / 180.0 / 86400.0},
    "dimensionless": {"": 1.0},
}

"""The 6-DOF angle-of-attack study: what a body-mounted axial accelerometer reads.

A capsule with an Apollo-like spherical-cap forebody (nose radius 1.2 D, cap
half-angle asin(1 / 2.4) = 24.6 deg) enters at the nominal conditions with an
initial angle of attack. Its aerodynamics are modified Newtonian,
Cp = Cp_max (n . v)^2 on the cap (the backshell is shadowed), integrated over
the cap by Gauss-Legendre quadrature (:func:`newtonian_coefficients`): axial
and normal force C_A(alpha), C_N(alpha). The cap's pressure forces pass
through the sphere centre, so about a CG at ``cg_from_nose`` D behind the nose
the pitching moment is C_m = -C_N (R_n - x_cg) / D (statically stable), and
pitch damping C_mq q D / (2V) is added. JSBSim's 6-DOF flies it, on our planet
and atmosphere (:mod:`sim.jsbsim.plant`), and gives the oscillation and its
growth or decay with dynamic pressure.

Measured per initial amplitude: the body-axis reading (aerodynamic force
along -x over mass) against the true drag deceleration (the wind-axis force
over mass) through the pulse; the mean reading error over one oscillation
period at the peak and at the 12% point, and beside it the 3-DOF model's
(the IMU's ``force_direction`` law for the same capsule, at the 6-DOF's
instantaneous angle of attack: ``*_3dof``); and the deploy velocity of the
trigger (``flightsw``, noise-free, three equal channels at 100 Hz) fed the
body-axis reading, with the angle-of-attack bias (0.02) and without, against
the deploy velocity of the same trigger fed the true drag.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sim.jsbsim.plant import (
    LBF_N,
    JsbsimError,
    planet_xml,
    quiet_stdout,
    require_jsbsim,
)
from sim.physics.aerodynamics import (
    CP_MAX_HYPERSONIC,
    force_direction_table,
    sphere_cone_coefficients,
)
from sim.sensors.imu import force_direction_reading
from sim.units import FT_M, SLUG_KG

NOSE_RADIUS_OVER_D = 1.2


def cap_half_angle_rad(nose_radius_over_d: float = NOSE_RADIUS_OVER_D) -> float:
    """Half-angle of the spherical cap, seen from the sphere centre."""
    return math.asin(0.5 / nose_radius_over_d)


def newtonian_coefficients(alpha_rad: float, cp_max: float = CP_MAX_HYPERSONIC,
                           nose_radius_over_d: float = NOSE_RADIUS_OVER_D,
                           n: int = 48) -> tuple[float, float]:
    """Modified-Newtonian C_A and C_N of the study's spherical cap, on the base area
    pi D^2 / 4 (:func:`sim.physics.aerodynamics.sphere_cone_coefficients` without a cone)."""
    return sphere_cone_coefficients(alpha_rad, nose_radius_over_d, None, cp_max, n)


@dataclass(frozen=True)
class Capsule:
    """The study's capsule (SI)."""

    diameter_m: float = 2.0
    cg_from_nose: float = 0.26  # of D
    cmq: float = -0.1  # pitch damping derivative, per rad (q D / 2V)
    ballistic_kg_m2: float = 31.417  # m / (C_A(0) A), the paper's 0.2 slug/ft^2
    radius_of_gyration: float = 0.35  # of D, pitch

    @property
    def area_m2(self) -> float:
        """Base area."""
        return math.pi * self.diameter_m ** 2 / 4.0

    @property
    def mass_kg(self) -> float:
        """m = beta C_A(0) A."""
        return self.ballistic_kg_m2 * newtonian_coefficients(0.0)[0] * self.area_m2

    @property
    def iyy_kg_m2(self) -> float:
        """Pitch inertia."""
        return self.mass_kg * (self.radius_of_gyration * self.diameter_m) ** 2

    def moment_arm(self) -> float:
        """(R_n - x_cg) / D: the lever of the normal force about the CG."""
        return NOSE_RADIUS_OVER_D - self.cg_from_nose


def _capsule_xml(cap: Capsule, alphas_deg: list[float]) -> str:
    ca = []
    cn = []
    for a in alphas_deg:
        c_a, c_n = newtonian_coefficients(math.radians(a))
        ca.append(c_a)
        cn.append(c_n)
    arm = cap.moment_arm()

    def table(values: list[float]) -> str:
        rows = "\n".join(f"{math.radians(a)!r} {v!r}" for a, v in zip(alphas_deg, values,
                                                                        strict=True))
        return ('<table><independentVar lookup="row">aero/alpha-rad</independentVar>'
                f"<tableData>\n{rows}\n</tableData></table>")

    s_ft2 = cap.area_m2 / FT_M ** 2
    d_ft = cap.diameter_m / FT_M
    qs = "<property>aero/qbar-psf</property><property>metrics/Sw-sqft</property>"
    return f"""<?xml version="1.0"?>
<fdm_config name="aoa_capsule" version="2.0" release="PRODUCTION">
  <metrics>
    <wingarea unit="FT2"> {s_ft2!r} </wingarea><wingspan unit="FT"> {d_ft!r} </wingspan>
    <chord unit="FT"> {d_ft!r} </chord>
    <location name="AERORP" unit="IN"><x>0</x><y>0</y><z>0</z></location>
    <location name="EYEPOINT" unit="IN"><x>0</x><y>0</y><z>0</z></location>
    <location name="VRP" unit="IN"><x>0</x><y>0</y><z>0</z></location>
  </metrics>
  <mass_balance>
    <ixx unit="SLUG*FT2"> {cap.iyy_kg_m2 / SLUG_KG / FT_M ** 2!r} </ixx>
    <iyy unit="SLUG*FT2"> {cap.iyy_kg_m2 / SLUG_KG / FT_M ** 2!r} </iyy>
    <izz unit="SLUG*FT2"> {cap.iyy_kg_m2 / SLUG_KG / FT_M ** 2!r} </izz>
    <emptywt unit="LBS"> {cap.mass_kg / SLUG_KG * 32.174049!r} </emptywt>
    <location name="CG" unit="IN"><x>0</x><y>0</y><z>0</z></location>
  </mass_balance>
  <ground_reactions/>
  <propulsion/>
  <aerodynamics>
    <axis name="AXIAL"><function name="aero/force/aoa-axial"><product>{qs}{table(ca)}
    </product></function></axis>
    <axis name="NORMAL"><function name="aero/force/aoa-normal"><product>{qs}{table(cn)}
    </product></function></axis>
    <axis name="SIDE"><function name="aero/force/aoa-side"><value>0.0</value></function></axis>
    <axis name="PITCH">
      <function name="aero/moment/aoa-static"><product>{qs}<property>metrics/cbarw-ft</property>
        <value>{-arm!r}</value>{table(cn)}</product></function>
      <function name="aero/moment/aoa-damping"><product>{qs}<property>metrics/cbarw-ft</property>
        <value>{cap.cmq!r}</value><property>velocities/q-aero-rad_sec</property>
        <property>aero/ci2vel</property></product></function>
    </axis>
  </aerodynamics>
</fdm_config>
"""


@dataclass
class AoaRun:
    """One flight of the study (sampled at 100 Hz)."""

    amplitude_deg: float
    time_s: list[float] = field(default_factory=list)
    velocity_mps: list[float] = field(default_factory=list)
    alpha_deg: list[float] = field(default_factory=list)
    qbar_pa: list[float] = field(default_factory=list)
    reading_mps2: list[float] = field(default_factory=list)
    true_drag_mps2: list[float] = field(default_factory=list)


def fly(amplitude_deg: float, cap: Capsule | None = None, rate_hz: float = 100.0,
        substeps: int = 10) -> AoaRun:
    """JSBSim 6-DOF of the nominal entry with an initial angle of attack."""
    from sim.closedloop.scenario import load_scenario

    cap = cap or Capsule()
    jsbsim = require_jsbsim()
    sc = load_scenario("nominal")
    case = sc.case
    params = case.params()
    s0 = case.initial_state()
    out = AoaRun(amplitude_deg)
    with tempfile.TemporaryDirectory(prefix="chute-aoa-") as tmp:
        root = Path(tmp)
        (root / "aircraft" / "aoa_capsule").mkdir(parents=True)
        (root / "planet.xml").write_text(planet_xml(params, case.tables(), s0.altitude_m))
        alphas = [float(a) for a in np.arange(-60.0, 60.5, 1.0)]
        (root / "aircraft" / "aoa_capsule" / "aoa_capsule.xml").write_text(
            _capsule_xml(cap, alphas))
        with quiet_stdout():
            fdm = jsbsim.FGFDMExec(str(root), None)
            fdm.set_debug_level(0)
            fdm.set_aircraft_path("aircraft")
            ok = fdm.load_planet(str(root / "planet.xml"), False) and fdm.load_model(
                "aoa_capsule")
        if not ok:
            raise JsbsimError("JSBSim refused the generated 6-DOF capsule")
        fdm["ic/h-sl-ft"] = s0.altitude_m / FT_M
        fdm["ic/vt-fps"] = s0.velocity_mps / FT_M
        fdm["ic/gamma-deg"] = math.degrees(s0.flight_path_angle_rad)
        fdm["ic/alpha-deg"] = amplitude_deg
        fdm["ic/psi-true-deg"] = 90.0
        fdm["ic/lat-geod-deg"] = 0.0
        fdm["ic/long-gc-deg"] = 0.0
        fdm.set_dt(1.0 / (rate_hz * substeps))
        for k in ("rate/translational", "position/translational", "rate/rotational",
                  "position/rotational"):
            fdm[f"simulation/integrator/{k}"] = 5
        fdm.run_ic()
        mass = cap.mass_kg
        k = 0
        while True:
            v = fdm["velocities/vt-fps"] * FT_M
            h = fdm["position/h-sl-ft"] * FT_M
            if k:
                out.time_s.append(k / rate_hz)
                out.velocity_mps.append(v)
                out.alpha_deg.append(fdm["aero/alpha-deg"])
                out.qbar_pa.append(fdm["aero/qbar-psf"] * 47.88025898)
                out.reading_mps2.append(-fdm["forces/fbx-aero-lbs"] * LBF_N / mass)
                out.true_drag_mps2.append(fdm["forces/fwx-aero-lbs"] * LBF_N / mass)
            if h < 5000.0 or v < 300.0 or k > 200 * rate_hz:
                break
            for _ in range(substeps):
                fdm.run()
            k += 1
    return out


def _trigger_deploy_velocity(run: AoaRun, signal: list[float], aoa_bias: float) -> float:
    """The velocity at which the noise-free trigger deploys on a decel series (100 Hz)."""
    from flightsw import (
        Command,
        CommandId,
        Inputs,
        build_params,
        handle_command,
        initial_state,
        step,
    )
    from flightsw.trigger import Mode

    p = build_params({"aoa_bias": aoa_bias})
    st = initial_state(p)
    st, _ = handle_command(st, Command(0, CommandId.ARM), p)
    for k, x in enumerate(signal):
        st, _ = step(st, Inputs(k, (x, x, x), (True, True, True), (False, False, False)), p)
        if st.mode == Mode.DEPLOY_COMMANDED:
            return run.velocity_mps[k]
    return math.nan


def _window_mean(values: np.ndarray, i: int, half: int) -> float:
    lo, hi = max(0, i - half), min(values.size, i + half + 1)
    return float(np.mean(values[lo:hi]))


def analyse(run: AoaRun, reference: AoaRun) -> dict[str, Any]:
    """The reading errors and deploy-velocity errors of one amplitude (see module doc)."""
    reading = np.array(run.reading_mps2)
    true = np.array(run.true_drag_mps2)
    alpha = np.array(run.alpha_deg)
    ratio = reading / np.where(true > 0, true, np.nan)
    ipk = int(np.nanargmax(true))
    level = 0.12 * true[ipk]
    i12 = ipk + int(np.argmax(true[ipk:] <= level))
    # one oscillation period around the peak, from the crossings of alpha through its
    # local (1 s) mean; a flight without oscillation averages over 0.2 s
    window = alpha[max(0, ipk - 100):ipk + 101]
    centred = window - np.mean(window)
    sign = np.signbit(centred)
    crossings = np.nonzero(sign[1:] != sign[:-1])[0]
    if crossings.size >= 3 and np.max(np.abs(centred)) > 1e-6:
        period = round(2 * float(np.mean(np.diff(crossings))))
    else:
        period = 20
    half = max(1, period // 2)
    ref_v = _trigger_deploy_velocity(reference, reference.true_drag_mps2, 0.0)
    v_bias = _trigger_deploy_velocity(run, run.reading_mps2, 0.02)
    v_none = _trigger_deploy_velocity(run, run.reading_mps2, 0.0)
    v_true = _trigger_deploy_velocity(run, run.true_drag_mps2, 0.0)

    def amp(i: int) -> float:
        lo, hi = max(0, i - half), min(alpha.size, i + half + 1)
        return float(0.5 * (alpha[lo:hi].max() - alpha[lo:hi].min()))

    # the 3-DOF model of the same vehicle and oscillation: the IMU's force-direction law
    # (the capsule's C_A / (C_A cos a + C_N sin a) on its 1-deg table) at the 6-DOF's
    # instantaneous angle of attack, averaged over the same windows
    table = capsule_force_table()
    ratio3 = np.array([force_direction_reading(table, math.radians(a)) for a in alpha])
    return {
        "amplitude_deg": run.amplitude_deg,
        "alpha_amplitude_at_peak_deg": amp(ipk),
        "alpha_amplitude_at_12pct_deg": amp(i12),
        "oscillation_period_s": period / 100.0,
        "reading_error_at_peak": _window_mean(ratio, ipk, half) - 1.0,
        "reading_error_at_12pct": _window_mean(ratio, i12, half) - 1.0,
        "reading_error_at_peak_3dof": _window_mean(ratio3, ipk, half) - 1.0,
        "reading_error_at_12pct_3dof": _window_mean(ratio3, i12, half) - 1.0,
        "deploy_velocity_true_drag_mps": v_true,
        "deploy_velocity_reading_bias_mps": v_bias,
        "deploy_velocity_reading_no_bias_mps": v_none,
        "deploy_velocity_error_bias": v_bias / ref_v - 1.0,
        "deploy_velocity_error_no_bias": v_none / ref_v - 1.0,
        "reference_deploy_velocity_mps": ref_v,
    }


def capsule_force_table() -> tuple[float, ...]:
    """The study capsule's reading / drag on the IMU's 0..60 deg grid (force-direction law)."""
    return force_direction_table(lambda a: newtonian_coefficients(a)[0],
                                 lambda a: newtonian_coefficients(a)[1])


def steady_reading_ratio(alpha_rad: float) -> float:
    """Body-axis reading over drag at a held angle of attack: C_A / (C_A cos a + C_N sin a)."""
    ca, cn = newtonian_coefficients(alpha_rad)
    return ca / (ca * math.cos(alpha_rad) + cn * math.sin(alpha_rad))


def study(amplitudes_deg: list[float]) -> tuple[list[dict[str, Any]], dict[float, AoaRun]]:
    """Every amplitude, each against the zero-amplitude flight's true-drag deploy.

    Raises
    ------
    ValueError
        An amplitude outside [0, 45] deg (the aerodynamic tables end at 60 deg).
    """
    for a in amplitudes_deg:
        if not (math.isfinite(a) and 0.0 <= a <= 45.0):
            raise ValueError(f"amplitude {a!r} deg is out of range; allowed [0, 45] deg")
    reference = fly(0.0)
    runs = {a: (reference if a == 0.0 else fly(a)) for a in amplitudes_deg}
    rows = []
    for a in amplitudes_deg:
        row = analyse(runs[a], reference)
        row["steady_reading_ratio"] = steady_reading_ratio(math.radians(a))
        rows.append(row)
    return rows, runs


def aoa_figure(runs: dict[float, AoaRun]) -> Any:
    """Angle of attack and reading / true drag against time, per amplitude (a Figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, layout="constrained")
    for a, r in sorted(runs.items()):
        t = np.array(r.time_s)
        true = np.array(r.true_drag_mps2)
        ok = true > 1.0
        ax1.plot(t, r.alpha_deg, lw=0.6, label=f"alpha0 = {a:g} deg")
        ax2.plot(t[ok], np.array(r.reading_mps2)[ok] / true[ok], lw=0.6,
                 label=f"alpha0 = {a:g} deg")
    ax1.set_ylabel("angle of attack, deg")
    ax2.set_ylabel("body-axis reading / true D/m (dimensionless)")
    ax2.set_xlabel("time since entry state, s")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("6-DOF (JSBSim): Apollo-like spherical cap, modified Newtonian", fontsize=9)
    return fig


def write_plot(runs: dict[float, AoaRun], path: Path) -> None:
    """:func:`aoa_figure` as a PNG, written atomically."""
    import matplotlib.pyplot as plt

    from sim.files import save_figure_atomic

    fig = aoa_figure(runs)
    try:
        save_figure_atomic(fig, path)
    finally:
        plt.close(fig)

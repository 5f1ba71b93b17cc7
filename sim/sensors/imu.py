"""Accelerometer model: per-channel errors, angle-of-attack coupling, faults.

One axial accelerometer channel reads, at sample tick k (t = k / rate)::

    u  = f(alpha(t)) * D/m * cos(delta) + (L/m) sin(delta)     body-axis reading
    y  = low-pass(u)                                           damped sensor (optional)
    x  = (1 + s) y + b + sigma n_k                             scale, bias, white noise
    x  = faults(x)                                             per channel and window
    x  = q round(x / q),  clipped at +-full scale (flagged saturated)

* f(alpha) is the axial reading factor of an oscillating body axis
  (docs/reference.md section 5): law ``"axial_force"`` f = 1 - d (sin a / sin a_ref)^2,
  an axial-force coefficient falling by d (default 4%) at a_ref = 20 deg, whose
  cycle average over a +-20 deg oscillation is 2% low (the note's "about 2%");
  law ``"cosine"`` f = cos a (a sensitive axis tilted off the drag vector;
  cycle average J0(20 deg) = 0.970); law ``"force_direction"`` f = the
  vehicle's C_A / (C_A cos a + C_N sin a) at |a| (the axial force over the
  wind-axis drag, :mod:`sim.physics.aerodynamics`; a blunt capsule reads
  high), from its table on 0..60 deg by 1 deg, linear between, held beyond.
* alpha(t) = A(q) sin(2 pi f t + phase), A(q) = A_ref (q_ref / q)^p (p = 1/4 is
  the classical convergence of a ballistic body's oscillation with dynamic
  pressure), capped at ``max_amplitude``; q_ref = 0 keeps A constant.
* sigma = noise density * sqrt(sample rate).

Randomness is a pure function of (seed, run, channel, tick): each channel's
noise is :func:`sim.rng.normal` of stream ``channel`` at counter ``tick`` (the
garbage fault's draws use stream ``STREAM_GARBAGE + channel``), so a run is
reproducible alone and bit-identical on any worker, whatever faults are active.

The model is a pure function, :func:`imu_sample` of (:class:`ImuParams`,
:class:`ImuState`, tick, truth), built from the dataclasses by
:func:`imu_params`; the same source runs interpreted (:class:`ImuReader`, the
closed loop) and compiled (the campaign kernel).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from sim.rng import normal, uniform

#: Fault kinds and what ``value_mps2`` means for each.
FAULT_KINDS: dict[str, str] = {
    "sign_inversion": "reading negated (value unused)",
    "stuck": "output frozen at its value when the window opens (value unused)",
    "dropout": "sensor validity flag false (value unused)",
    "nan": "reading NaN (value unused)",
    "spike": "reading replaced by value_mps2",
    "bias_step": "value_mps2 added to the reading",
    "saturation_burst": "full scale reduced to value_mps2 (clips and flags)",
    "garbage": "each sample NaN, +full scale or -full scale at random (value unused)",
}

#: Numeric codes of the fault kinds inside :class:`ImuParams` (append-only).
FAULT_CODES: dict[str, int] = {name: i for i, name in enumerate(FAULT_KINDS)}
_SIGN, _STUCK, _DROPOUT, _NAN, _SPIKE, _BIAS, _SATURATION, _GARBAGE = range(8)
_LAW_AXIAL = 0
_LAW_COSINE = 1
_LAW_FORCE = 2
#: The IMU's angle-of-attack coupling laws (module docstring).
AOA_LAWS = ("axial_force", "cosine", "force_direction")
#: Rows and spacing of the force-direction table (sim.physics.aerodynamics.FORCE_TABLE_*).
FORCE_ROWS = 61
_FORCE_STEP_RAD = math.pi / 180.0
#: The force-direction table as the fixed-length tuple the setup rows carry.
ForceTable = tuple[(float,) * FORCE_ROWS]  # type: ignore[misc]
#: Channels the flight software reads (absent ones are padded as invalid).
N_CHANNELS = 3


@dataclass(frozen=True)
class ChannelModel:
    """Error model of one accelerometer channel (SI)."""

    bias_mps2: float = 0.0
    scale_factor_error: float = 0.0
    misalignment_rad: float = 0.0
    noise_density_mps2_rthz: float = 0.0
    quantization_mps2: float = 0.0
    full_scale_mps2: float = 2000.0


@dataclass(frozen=True)
class AoaModel:
    """Angle-of-attack oscillation seen by a body-mounted axial accelerometer."""

    amplitude_rad: float = 0.0
    frequency_hz: float = 0.0
    phase_rad: float = 0.0
    reference_dynamic_pressure_pa: float = 0.0
    q_exponent: float = 0.25
    max_amplitude_rad: float = math.radians(45.0)
    law: str = "axial_force"
    axial_drop_at_reference: float = 0.04
    reference_angle_rad: float = math.radians(20.0)
    sensor_bandwidth_hz: float = 0.0
    #: law "force_direction": reading / drag at 0, 1, ..., 60 deg (the vehicle's)
    force_table: tuple[float, ...] = ()

    def reading_factor(self, time_s: float, dynamic_pressure_pa: float) -> float:
        """f(alpha(t)): the body-axis reading over the true D/m (see :func:`reading_factor`)."""
        model = ImuModel((ChannelModel(),), 1.0, self)
        return reading_factor(imu_params(model, 0, 0), time_s, dynamic_pressure_pa)

    def cycle_mean_reading(self, dynamic_pressure_pa: float, phases: int = 256) -> float:
        """The reading factor averaged over one oscillation cycle at a dynamic pressure:
        (1 / 2 pi) int f(A(q) sin phi) dphi (midpoint rule over ``phases`` points,
        exact to rounding for the smooth laws and ~1e-5 at the tabulated law's kinks)."""
        return cycle_mean_factor(self.params(), dynamic_pressure_pa, phases)

    def params(self) -> ImuParams:
        """The oscillation's :class:`ImuParams` (one ideal channel): what
        :func:`cycle_mean_factor` and :func:`cycle_mean_factors` take."""
        return imu_params(ImuModel((ChannelModel(),), 1.0, self), 0, 0)


@dataclass(frozen=True)
class FaultInjection:
    """One fault on some channels over a window of ticks [start_tick, end_tick)."""

    kind: str
    channels: tuple[int, ...]
    start_tick: int
    end_tick: int
    value_mps2: float = 0.0


@dataclass(frozen=True)
class ImuModel:
    """All channels of the accelerometer assembly."""

    channels: tuple[ChannelModel, ...]
    sample_rate_hz: float
    aoa: AoaModel = field(default_factory=AoaModel)
    faults: tuple[FaultInjection, ...] = ()

    def reader(self, seed: int, run: int = 0) -> ImuReader:
        """A sampler for one run (holds the noise streams and sensor state)."""
        return ImuReader(self, seed, run)



class ImuParams(NamedTuple):
    """An :class:`ImuModel` for one run in the form :func:`imu_sample` uses (SI).

    Per-channel fields are 3-tuples; channels past ``n_channels`` are padded and
    read as invalid. Scalars only: the fault injections are a separate float64
    array (:func:`imu_faults`), so a compiled call on this tuple moves no array.
    """

    n_channels: int
    sample_rate_hz: float
    seed: int
    run: int
    gain: tuple[float, float, float]
    bias_mps2: tuple[float, float, float]
    cos_misalignment: tuple[float, float, float]
    sin_misalignment: tuple[float, float, float]
    sigma_mps2: tuple[float, float, float]
    quantization_mps2: tuple[float, float, float]
    full_scale_mps2: tuple[float, float, float]
    lowpass_gain: float
    aoa_amplitude_rad: float
    aoa_omega_rad_s: float
    aoa_phase_rad: float
    aoa_reference_q_pa: float
    aoa_q_exponent: float
    aoa_max_amplitude_rad: float
    aoa_law: int
    aoa_axial_drop: float
    aoa_inverse_sin_reference: float
    aoa_force_table: ForceTable


#: Columns of the fault array (:func:`imu_faults`), one row per injection.
FAULT_COLUMNS = ("kind", "channel_mask", "start_tick", "end_tick", "value_mps2")
#: Tick windows are held in float64 (exact to 2^53); "until the end" is this.
FAULT_END_OF_RUN = 2.0**62


class ChannelSensorState(NamedTuple):
    """What one channel carries from tick to tick."""

    primed: bool
    damped_mps2: float
    holding: bool
    held_mps2: float
    held_valid: bool
    held_saturated: bool


class ImuState(NamedTuple):
    """Sensor state of the three channels."""

    next_tick: int
    channel0: ChannelSensorState
    channel1: ChannelSensorState
    channel2: ChannelSensorState


#: Stream id of channel c's garbage-fault draws is this + c.
STREAM_GARBAGE = 100


def _pad3(values: list[float], fill: float) -> tuple[float, float, float]:
    v = [*values, fill, fill, fill][:N_CHANNELS]
    return (float(v[0]), float(v[1]), float(v[2]))


def imu_params(model: ImuModel, seed: int, run: int) -> ImuParams:
    """Precompute an :class:`ImuModel` for one run (trig of fixed angles, sigma, codes).

    Parameters
    ----------
    model : ImuModel
        The accelerometer assembly.
    seed : int
        Root seed, 0 <= seed < 2^63.
    run : int
        Run index, 0 <= run < 2^32.
    """
    chans = model.channels
    if not 1 <= len(chans) <= N_CHANNELS:
        raise ValueError(f"an IMU has 1 to {N_CHANNELS} channels, not {len(chans)}")
    rate = model.sample_rate_hz
    a = model.aoa
    bw = a.sensor_bandwidth_hz
    if a.law not in AOA_LAWS:
        raise ValueError(f"unknown angle-of-attack law {a.law!r}; known: {', '.join(AOA_LAWS)}")
    if a.law == "force_direction" and len(a.force_table) != FORCE_ROWS:
        raise ValueError(f"the force_direction law needs the vehicle's {FORCE_ROWS}-row "
                         f"reading table, got {len(a.force_table)} rows")
    force = tuple(float(x) for x in a.force_table) if a.force_table else (1.0,) * FORCE_ROWS
    return ImuParams(
        n_channels=len(chans), sample_rate_hz=float(rate), seed=int(seed), run=int(run),
        gain=_pad3([1.0 + c.scale_factor_error for c in chans], 1.0),
        bias_mps2=_pad3([c.bias_mps2 for c in chans], 0.0),
        cos_misalignment=_pad3([math.cos(c.misalignment_rad) for c in chans], 1.0),
        sin_misalignment=_pad3([math.sin(c.misalignment_rad) for c in chans], 0.0),
        # sigma per sample = density sqrt(rate)
        sigma_mps2=_pad3([c.noise_density_mps2_rthz * math.sqrt(rate) for c in chans], 0.0),
        quantization_mps2=_pad3([c.quantization_mps2 for c in chans], 0.0),
        full_scale_mps2=_pad3([c.full_scale_mps2 for c in chans], 1.0),
        lowpass_gain=1.0 - math.exp(-2.0 * math.pi * bw / rate) if bw else 1.0,
        aoa_amplitude_rad=float(a.amplitude_rad), aoa_omega_rad_s=2.0 * math.pi * a.frequency_hz,
        aoa_phase_rad=float(a.phase_rad), aoa_reference_q_pa=float(a.reference_dynamic_pressure_pa),
        aoa_q_exponent=float(a.q_exponent), aoa_max_amplitude_rad=float(a.max_amplitude_rad),
        aoa_law=AOA_LAWS.index(a.law),
        aoa_axial_drop=float(a.axial_drop_at_reference),
        aoa_inverse_sin_reference=1.0 / math.sin(a.reference_angle_rad),
        aoa_force_table=force,
    )


def imu_faults(model: ImuModel) -> np.ndarray:
    """The model's fault injections as a float64 array, one row per injection.

    Columns are :data:`FAULT_COLUMNS` (kind code, bit mask of the channels hit,
    first tick, end tick (exclusive), value); rows keep the model's order, which
    is the order :func:`imu_sample` applies them in. Ticks are clamped to
    :data:`FAULT_END_OF_RUN`, which no run reaches.
    """
    rows = []
    for f in model.faults:
        if f.kind not in FAULT_CODES:
            raise ValueError(f"unknown fault kind {f.kind!r}; known: {', '.join(FAULT_KINDS)}")
        rows.append((FAULT_CODES[f.kind], sum(1 << c for c in set(f.channels)),
                     min(float(f.start_tick), FAULT_END_OF_RUN),
                     min(float(f.end_tick), FAULT_END_OF_RUN), float(f.value_mps2)))
    return np.array(rows, dtype=np.float64).reshape(len(rows), len(FAULT_COLUMNS))


_IDLE_CHANNEL = ChannelSensorState(False, 0.0, False, 0.0, True, False)


def imu_initial_state() -> ImuState:
    """Sensor state before tick 0."""
    return ImuState(0, _IDLE_CHANNEL, _IDLE_CHANNEL, _IDLE_CHANNEL)


def oscillation_amplitude(params: ImuParams, dynamic_pressure_pa: float) -> float:
    """Oscillation amplitude A(q) = A_ref (q_ref / q)^p, capped, rad."""
    if params.aoa_reference_q_pa <= 0.0 or params.aoa_amplitude_rad == 0.0:
        return params.aoa_amplitude_rad
    if dynamic_pressure_pa <= 0.0:
        return params.aoa_max_amplitude_rad
    a = params.aoa_amplitude_rad * (params.aoa_reference_q_pa
                                    / dynamic_pressure_pa) ** params.aoa_q_exponent
    return min(a, params.aoa_max_amplitude_rad)


def cycle_mean_factor(params: ImuParams, dynamic_pressure_pa: float, phases: int) -> float:
    """The reading factor averaged over one oscillation cycle at a dynamic pressure.

    (1 / 2 pi) int_0^{2 pi} f(A(q) sin phi) dphi by the midpoint rule over ``phases``
    points: spectrally accurate for the smooth laws (a periodic analytic integrand),
    ~1e-5 at the tabulated law's 1-degree kinks.

    Parameters
    ----------
    params : ImuParams
        The oscillation and its law (:meth:`AoaModel.params`).
    dynamic_pressure_pa : float
        q, Pa (sets the amplitude A(q)).
    phases : int
        Midpoint-rule points over one cycle.

    Returns
    -------
    float
        The cycle-mean reading over the true D/m (1 without oscillation).
    """
    if params.aoa_amplitude_rad == 0.0:
        return 1.0
    amp = oscillation_amplitude(params, dynamic_pressure_pa)
    total = 0.0
    for k in range(phases):
        alpha = amp * math.sin(2.0 * math.pi * (k + 0.5) / phases)
        total += _law_factor(params, alpha)
    return total / phases


def cycle_mean_factors(params: ImuParams, dynamic_pressures_pa: np.ndarray,
                       phases: int) -> np.ndarray:
    """:func:`cycle_mean_factor` at each of an array of dynamic pressures (Pa).

    The loop the design's deploy-ratio scan compiles (``sim.jit.compile_function``):
    one call per run covers every ratio of its grid.
    """
    out = np.empty(dynamic_pressures_pa.size)
    for i in range(dynamic_pressures_pa.size):
        out[i] = cycle_mean_factor(params, dynamic_pressures_pa[i], phases)
    return out


def reading_factor(params: ImuParams, time_s: float, dynamic_pressure_pa: float) -> float:
    """f(alpha(t)): the body-axis reading over the true D/m (module docstring).

    Parameters
    ----------
    params : ImuParams
        The model.
    time_s : float
        t = tick / rate, s.
    dynamic_pressure_pa : float
        q, Pa.
    """
    if params.aoa_amplitude_rad == 0.0:
        return 1.0
    alpha = oscillation_amplitude(params, dynamic_pressure_pa) * math.sin(
        params.aoa_omega_rad_s * time_s + params.aoa_phase_rad)
    return _law_factor(params, alpha)


def _law_factor(params: ImuParams, alpha: float) -> float:
    """The law's reading factor at an instantaneous angle of attack (module docstring)."""
    if params.aoa_law == _LAW_COSINE:
        return math.cos(alpha)
    if params.aoa_law == _LAW_FORCE:
        return force_direction_reading(params.aoa_force_table, alpha)
    s = math.sin(alpha) * params.aoa_inverse_sin_reference
    return 1.0 - params.aoa_axial_drop * s * s


def force_direction_reading(table: tuple[float, ...], alpha_rad: float) -> float:
    """The force-direction law's reading / drag at an angle of attack (module docstring).

    Parameters
    ----------
    table : tuple of float
        reading / drag at 0, 1, ..., 60 deg.
    alpha_rad : float
        a, rad (the law is even in a).
    """
    x = abs(alpha_rad) / _FORCE_STEP_RAD
    last = len(table) - 1
    if x >= last:
        return table[last]
    i = int(x)
    return table[i] + (x - i) * (table[i + 1] - table[i])


def _sample_channel(params: ImuParams, faults: np.ndarray, st: ChannelSensorState, c: int,
                    tick: int, axial_mps2: float, lift_per_mass_mps2: float
                    ) -> tuple[ChannelSensorState, float, bool, bool]:
    u = axial_mps2 * params.cos_misalignment[c] + lift_per_mass_mps2 * params.sin_misalignment[c]
    y = u
    if st.primed:
        y = st.damped_mps2 + params.lowpass_gain * (u - st.damped_mps2)
    sigma = params.sigma_mps2[c]
    noise = normal(params.seed, params.run, c, tick) if sigma > 0.0 else 0.0
    x = params.gain[c] * y + params.bias_mps2[c] + sigma * noise
    full_scale = params.full_scale_mps2[c]
    ok = c < params.n_channels
    stuck = False
    for i in range(faults.shape[0]):
        if (int(faults[i, 1]) >> c) & 1 == 0:
            continue
        if not faults[i, 2] <= tick < faults[i, 3]:
            continue
        kind = int(faults[i, 0])
        if kind == _SIGN:
            x = -x
        elif kind == _BIAS:
            x += faults[i, 4]
        elif kind == _SPIKE:
            x = faults[i, 4]
        elif kind == _SATURATION:
            full_scale = min(full_scale, faults[i, 4])
        elif kind == _NAN:
            x = math.nan
        elif kind == _GARBAGE:
            r = uniform(params.seed, params.run, STREAM_GARBAGE + c, tick)
            fs = params.full_scale_mps2[c]
            x = math.nan if r < 1.0 / 3.0 else (fs if r < 2.0 / 3.0 else -fs)
        elif kind == _DROPOUT:
            ok = False
        elif kind == _STUCK:
            stuck = True
    saturated = False
    if math.isfinite(x):
        q = params.quantization_mps2[c]
        if q > 0.0:
            x = q * round(x / q)
        if abs(x) >= full_scale:
            x = math.copysign(full_scale, x)
            saturated = True
    # the output word is IEEE single (as in MAVLink HIL_SENSOR.xacc): a flight computer
    # behind a link sees exactly the bits the in-process loop and the campaign kernel see
    x = np.float64(np.float32(x))
    if stuck:
        if not st.holding:
            return ChannelSensorState(True, y, True, x, ok, saturated), x, ok, saturated
        return (ChannelSensorState(True, y, True, st.held_mps2, st.held_valid,
                                   st.held_saturated),
                st.held_mps2, st.held_valid, st.held_saturated)
    return ChannelSensorState(True, y, False, 0.0, True, False), x, ok, saturated


def imu_sample(params: ImuParams, faults: np.ndarray, state: ImuState, tick: int,
               drag_per_mass_mps2: float,
               lift_per_mass_mps2: float, dynamic_pressure_pa: float
               ) -> tuple[ImuState, tuple[float, float, float], tuple[bool, bool, bool],
                          tuple[bool, bool, bool]]:
    """Readings, validity and saturation flags of the three channels at a tick.

    Parameters
    ----------
    params : ImuParams
        From :func:`imu_params`.
    faults : numpy.ndarray, shape (n, len(FAULT_COLUMNS))
        From :func:`imu_faults`.
    state : ImuState
        From :func:`imu_initial_state` or the previous tick; ``state.next_tick``
        must equal ``tick`` (the damped sensor and stuck holds advance per tick).
    tick : int
        Sample index, t = tick / rate.
    drag_per_mass_mps2, lift_per_mass_mps2 : float
        True D/m and L/m, m/s^2.
    dynamic_pressure_pa : float
        q, Pa (drives the oscillation amplitude).

    Returns
    -------
    (ImuState, readings m/s^2, valid, saturated)
    """
    if tick != state.next_tick:
        # the sensor filter and stuck holds advance per tick: a skip is a caller bug
        raise ValueError("IMU ticks must be consecutive")
    t = tick / params.sample_rate_hz
    axial = reading_factor(params, t, dynamic_pressure_pa) * drag_per_mass_mps2
    s0, x0, v0, f0 = _sample_channel(params, faults, state.channel0, 0, tick, axial,
                                  lift_per_mass_mps2)
    s1, x1, v1, f1 = _sample_channel(params, faults, state.channel1, 1, tick, axial,
                                  lift_per_mass_mps2)
    s2, x2, v2, f2 = _sample_channel(params, faults, state.channel2, 2, tick, axial,
                                  lift_per_mass_mps2)
    return ImuState(tick + 1, s0, s1, s2), (x0, x1, x2), (v0, v1, v2), (f0, f1, f2)


class ImuReader:
    """Samples an :class:`ImuModel` tick by tick (every tick, in order, from 0)."""

    def __init__(self, model: ImuModel, seed: int, run: int) -> None:
        self.model = model
        self.params = imu_params(model, seed, run)
        self.faults = imu_faults(model)
        self._state = imu_initial_state()
        self._n = len(model.channels)

    def sample(self, tick: int, drag_per_mass_mps2: float, lift_per_mass_mps2: float,
               dynamic_pressure_pa: float
               ) -> tuple[tuple[float, ...], tuple[bool, ...], tuple[bool, ...]]:
        """Readings, validity flags and saturation flags of the model's channels at a tick.

        Parameters
        ----------
        tick : int
            Sample index (t = tick / rate): 0, 1, 2, ...
        drag_per_mass_mps2, lift_per_mass_mps2 : float
            True D/m and L/m, m/s^2.
        dynamic_pressure_pa : float
            q, Pa (drives the oscillation amplitude).
        """
        if tick != self._state.next_tick:
            raise ValueError(f"IMU ticks must be consecutive: expected {self._state.next_tick}, "
                             f"got {tick}")
        self._state, x, ok, sat = imu_sample(self.params, self.faults, self._state, tick,
                                             drag_per_mass_mps2,
                                             lift_per_mass_mps2, dynamic_pressure_pa)
        n = self._n
        return x[:n], ok[:n], sat[:n]

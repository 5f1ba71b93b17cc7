"""Accelerometer model: per-channel errors, angle-of-attack coupling, faults.

One axial accelerometer channel reads, at sample tick k (t = k / rate)::

    u  = f(alpha(t)) * D/m * cos(delta) + (L/m) sin(delta)     body-axis reading
    y  = low-pass(u)                                           damped sensor (optional)
    x  = (1 + s) y + b + sigma n_k                             scale, bias, white noise
    x  = faults(x)                                             per channel and window
    x  = q round(x / q),  clipped at +-full scale (flagged saturated)

* f(alpha) is the axial reading factor of an oscillating body axis
  (REFERENCE.md section 5): law ``"axial_force"`` f = 1 - d (sin a / sin a_ref)^2,
  an axial-force coefficient falling by d (default 4%) at a_ref = 20 deg, whose
  cycle average over a +-20 deg oscillation is 2% low (the note's "about 2%");
  law ``"cosine"`` f = cos a (a sensitive axis tilted off the drag vector;
  cycle average J0(20 deg) = 0.970).
* alpha(t) = A(q) sin(2 pi f t + phase), A(q) = A_ref (q_ref / q)^p (p = 1/4 is
  the classical convergence of a ballistic body's oscillation with dynamic
  pressure), capped at ``max_amplitude``; q_ref = 0 keeps A constant.
* sigma = noise density * sqrt(sample rate).

Randomness is a pure function of (seed, run, channel): each channel draws from
its own ``numpy.random.SeedSequence([seed, run, channel])`` stream, the same
number of draws every tick whatever faults are active, so a run is
reproducible alone and bit-identical on any worker.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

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

_BLOCK = 4096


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

    def amplitude(self, dynamic_pressure_pa: float) -> float:
        """Oscillation amplitude A(q), rad."""
        if self.reference_dynamic_pressure_pa <= 0.0 or self.amplitude_rad == 0.0:
            return self.amplitude_rad
        if dynamic_pressure_pa <= 0.0:
            return self.max_amplitude_rad
        a = self.amplitude_rad * (self.reference_dynamic_pressure_pa
                                  / dynamic_pressure_pa) ** self.q_exponent
        return min(a, self.max_amplitude_rad)

    def reading_factor(self, time_s: float, dynamic_pressure_pa: float) -> float:
        """f(alpha(t)): the body-axis reading over the true D/m."""
        if self.amplitude_rad == 0.0:
            return 1.0
        alpha = self.amplitude(dynamic_pressure_pa) * math.sin(
            2.0 * math.pi * self.frequency_hz * time_s + self.phase_rad)
        if self.law == "cosine":
            return math.cos(alpha)
        s = math.sin(alpha) / math.sin(self.reference_angle_rad)
        return 1.0 - self.axial_drop_at_reference * s * s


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


class ImuReader:
    """Samples an :class:`ImuModel` tick by tick (every tick, in order, from 0)."""

    def __init__(self, model: ImuModel, seed: int, run: int) -> None:
        self.model = model
        n = len(model.channels)
        self._streams = [np.random.default_rng(np.random.SeedSequence([seed, run, c]))
                         for c in range(n)]
        self._noise = [np.empty(0)] * n
        self._uniform = [np.empty(0)] * n
        self._block_start = -_BLOCK
        self._next_tick = 0
        self._sigma = [c.noise_density_mps2_rthz * math.sqrt(model.sample_rate_hz)
                       for c in model.channels]
        bw = model.aoa.sensor_bandwidth_hz
        self._lowpass = 1.0 - math.exp(-2.0 * math.pi * bw / model.sample_rate_hz) if bw else 1.0
        self._damped: list[float | None] = [None] * n
        self._held: list[tuple[float, bool, bool] | None] = [None] * n
        self._active = [[f for f in model.faults if c in f.channels] for c in range(n)]

    def _draw(self, tick: int) -> int:
        j = tick - self._block_start
        if j >= _BLOCK:
            self._block_start = tick - tick % _BLOCK
            for c, rng in enumerate(self._streams):
                # fixed draw order per block keeps every tick's numbers independent of faults
                self._noise[c] = rng.standard_normal(_BLOCK)
                self._uniform[c] = rng.random(_BLOCK)
            j = tick - self._block_start
        return j

    def sample(self, tick: int, drag_per_mass_mps2: float, lift_per_mass_mps2: float,
               dynamic_pressure_pa: float
               ) -> tuple[tuple[float, ...], tuple[bool, ...], tuple[bool, ...]]:
        """Readings, validity flags and saturation flags of every channel at a tick.

        Parameters
        ----------
        tick : int
            Sample index (t = tick / rate): 0, 1, 2, ... (a dropped frame is sampled
            and then not delivered, so the noise of every tick is fixed).
        drag_per_mass_mps2, lift_per_mass_mps2 : float
            True D/m and L/m, m/s^2.
        dynamic_pressure_pa : float
            q, Pa (drives the oscillation amplitude).
        """
        if tick != self._next_tick:
            # the streams are drawn tick by tick: skipping one would shift every later draw
            raise ValueError(f"IMU ticks must be consecutive: expected {self._next_tick}, "
                             f"got {tick}")
        self._next_tick = tick + 1
        m = self.model
        j = self._draw(tick)
        t = tick / m.sample_rate_hz
        axial = m.aoa.reading_factor(t, dynamic_pressure_pa) * drag_per_mass_mps2
        values: list[float] = []
        valid: list[bool] = []
        sat: list[bool] = []
        for c, ch in enumerate(m.channels):
            u = axial * math.cos(ch.misalignment_rad) + lift_per_mass_mps2 * math.sin(
                ch.misalignment_rad)
            prev = self._damped[c]
            y = u if prev is None else prev + self._lowpass * (u - prev)
            self._damped[c] = y
            x = (1.0 + ch.scale_factor_error) * y + ch.bias_mps2 + self._sigma[c] * float(
                self._noise[c][j])
            full_scale = ch.full_scale_mps2
            ok = True
            stuck = False
            for f in self._active[c]:
                if not f.start_tick <= tick < f.end_tick:
                    continue
                kind = f.kind
                if kind == "sign_inversion":
                    x = -x
                elif kind == "bias_step":
                    x += f.value_mps2
                elif kind == "spike":
                    x = f.value_mps2
                elif kind == "saturation_burst":
                    full_scale = min(full_scale, f.value_mps2)
                elif kind == "nan":
                    x = math.nan
                elif kind == "garbage":
                    r = float(self._uniform[c][j])
                    x = math.nan if r < 1.0 / 3.0 else (
                        ch.full_scale_mps2 if r < 2.0 / 3.0 else -ch.full_scale_mps2)
                elif kind == "dropout":
                    ok = False
                elif kind == "stuck":
                    stuck = True
            saturated = False
            if math.isfinite(x):
                if ch.quantization_mps2 > 0.0:
                    x = ch.quantization_mps2 * round(x / ch.quantization_mps2)
                if abs(x) >= full_scale:
                    x = math.copysign(full_scale, x)
                    saturated = True
            if stuck:
                if self._held[c] is None:
                    self._held[c] = (x, ok, saturated)
                x, ok, saturated = self._held[c]  # type: ignore[misc]
            else:
                self._held[c] = None
            values.append(x)
            valid.append(ok)
            sat.append(saturated)
        return tuple(values), tuple(valid), tuple(sat)

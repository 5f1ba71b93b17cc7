"""The accelerometer model: errors, saturation, quantization, faults, seeding."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import j0

from sim.sensors.imu import AoaModel, ChannelModel, FaultInjection, ImuModel


def model(*faults: FaultInjection, **ch: float) -> ImuModel:
    return ImuModel((ChannelModel(**ch),) * 3, 100.0, AoaModel(), faults)


def read(m: ImuModel, n: int, value: float = 100.0, seed: int = 1, run: int = 0):
    r = m.reader(seed, run)
    return [r.sample(k, value, 0.0, 1000.0) for k in range(n)]


def test_scale_bias_quantization_and_saturation() -> None:
    (vals, valid, sat), = read(model(scale_factor_error=0.1, bias_mps2=2.0,
                                     quantization_mps2=0.5), 1, 100.0)
    assert vals == (112.0, 112.0, 112.0) and valid == (True,) * 3 and sat == (False,) * 3
    (vals, _, sat), = read(model(full_scale_mps2=50.0), 1, 100.0)
    assert vals == (50.0,) * 3 and sat == (True,) * 3


def test_noise_is_a_pure_function_of_seed_run_channel() -> None:
    m = model(noise_density_mps2_rthz=1.0)
    a, b = read(m, 50), read(m, 50)
    assert a == b
    c = read(m, 50, run=1)
    assert a != c
    x = np.array([s[0] for s in a])
    assert not np.array_equal(x[:, 0], x[:, 1])  # channels draw independent streams
    sigma = np.std(np.array([s[0][0] for s in read(m, 4000)]))
    assert sigma == pytest.approx(10.0, rel=0.05)  # density 1 x sqrt(100 Hz)


def test_faults_apply_only_inside_their_window_and_channels() -> None:
    f = FaultInjection("sign_inversion", (1,), 2, 4)
    out = read(model(f), 6)
    assert [s[0][1] for s in out] == [100.0, 100.0, -100.0, -100.0, 100.0, 100.0]
    assert all(s[0][0] == 100.0 for s in out)
    r = ImuModel((ChannelModel(),) * 3, 100.0, AoaModel(),
                 (FaultInjection("stuck", (0,), 1, 3),)).reader(1, 0)
    got = [r.sample(k, 10.0 * k, 0.0, 0.0)[0][0] for k in range(5)]
    assert got == [0.0, 10.0, 10.0, 30.0, 40.0]
    (vals, valid, _), = read(model(FaultInjection("dropout", (2,), 0, 9)), 1)
    assert valid == (True, True, False)
    (vals, _, _), = read(model(FaultInjection("nan", (0, 1, 2), 0, 9)), 1)
    assert all(math.isnan(v) for v in vals)


def test_aoa_reading_factor_averages_two_percent_low_at_20_deg() -> None:
    a = AoaModel(amplitude_rad=math.radians(20.0), frequency_hz=1.0)
    t = np.linspace(0.0, 1.0, 20001)[:-1]
    mean = np.mean([a.reading_factor(x, 1.0) for x in t])
    assert mean == pytest.approx(0.98, abs=0.002)  # the note's "about 2% low"
    # the axial-force law falls 4% at its 20 deg reference: f = 1 - 0.04 (sin a / sin 20)^2,
    # so at the top of the swing (t = 0.25 s) it reads 0.96 ...
    assert a.reading_factor(0.25, 1.0) == pytest.approx(0.96, abs=1e-12)
    # ... and over a cycle <sin^2(A sin wt)> = (1 - J0(2A)) / 2: the mean in closed form
    amp = math.radians(20.0)
    closed = 1.0 - 0.04 * (1.0 - j0(2.0 * amp)) / (2.0 * math.sin(amp) ** 2)
    assert mean == pytest.approx(closed, abs=1e-9)
    assert a.cycle_mean_reading(1.0) == pytest.approx(closed, abs=1e-9)
    c = AoaModel(amplitude_rad=math.radians(20.0), frequency_hz=1.0, law="cosine")
    mean_c = np.mean([c.reading_factor(x, 1.0) for x in t])
    # cycle average of cos(A sin wt) is J0(A): 0.96977 at 20 deg (reference.md section 5: 0.970)
    assert mean_c == pytest.approx(j0(math.radians(20.0)), abs=1e-9)


def test_ticks_must_be_consecutive() -> None:
    r = model().reader(1, 0)
    r.sample(0, 1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="consecutive: expected 1, got 2"):
        r.sample(2, 1.0, 0.0, 0.0)

"""A vehicle with drag = "cone": the sharp cone's C_D above cone_from_mach, the file's below."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sim.config import ConfigError
from sim.gas.cone import cone_drag_table
from sim.physics.vehicle import load_vehicle

BASE = '''description = "test cone"
drag = "cone"
cone_half_angle_deg = 20.0
mass_over_area_kg_m2 = 400.0
cd_mach_table = [[0.0, 0.5], [0.8, 0.55], [1.2, 0.45]]
'''


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "cone20.toml"
    p.write_text(text)
    return p


def test_cone_vehicle_table(tmp_path: Path) -> None:
    v = load_vehicle(write(tmp_path, BASE + "cone_from_mach = 1.5\n"))
    machs, cds = cone_drag_table(math.radians(20.0), 1.4, 1.5, 40.0)
    assert list(v.cd_mach[:3]) == [0.0, 0.8, 1.2]
    assert np.allclose(v.cd_mach[3:], machs) and np.allclose(v.cd_values[3:], cds)
    v.check_mach_range(39.0)
    with pytest.raises(ConfigError, match="ends at Mach 40"):
        v.check_mach_range(41.0)


@pytest.mark.parametrize(("extra", "words"), [
    ("cone_from_mach = 1.1\n", "below Mach 1.21"),
    ("", "needs cone_from_mach"),
    ("cone_from_mach = 1.0\n", "out of range"),
])
def test_cone_vehicle_errors(tmp_path: Path, extra: str, words: str) -> None:
    with pytest.raises(ConfigError, match=words):
        load_vehicle(write(tmp_path, BASE + extra))


def test_rows_above_the_join_are_refused(tmp_path: Path) -> None:
    text = BASE.replace("[1.2, 0.45]]", "[1.2, 0.45], [3.0, 0.3]]") + "cone_from_mach = 1.5\n"
    with pytest.raises(ConfigError, match="would be replaced"):
        load_vehicle(write(tmp_path, text))


def test_cone_keys_need_drag_cone(tmp_path: Path) -> None:
    text = 'm_over_cda_kg_m2 = 100.0\ncone_half_angle_deg = 20.0\n'
    with pytest.raises(ConfigError, match='needs drag = "cone"'):
        load_vehicle(write(tmp_path, text))

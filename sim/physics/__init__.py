"""The physics of entry: atmospheres, planets, vehicles, 3-DOF dynamics, heating,
Allen-Eggers closed forms, and the integrated trajectory with its events (SI)."""

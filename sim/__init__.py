"""The world the trigger flies in: units, planets, atmospheres, 3-DOF dynamics,
Allen-Eggers closed forms, heating constraint and the paper reproduction (SI inside)."""

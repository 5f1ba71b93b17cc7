"""Flown entries: the data of a vehicle that flew, its reconstruction flown again, and
its measured accelerometer fed through the trigger (``chute flown``, docs/validation.md)."""

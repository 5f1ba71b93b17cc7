"""The sensors the flight software reads: the accelerometer (IMU) model and its faults."""

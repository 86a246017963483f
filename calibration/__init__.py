"""Kinematic calibration of the head as built: measurements, the parameters they identify,
the identification itself, where to measure, and simulated heads to test it on."""

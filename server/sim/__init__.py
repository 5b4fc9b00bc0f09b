"""The simulated world: terrain sites, survey scanning, the PyBullet rover, sensors, faults."""

"""Register-file model of the VL6180X and its ranging physics, behind :class:`handctl.sim.i2c.SimI2CBus`."""

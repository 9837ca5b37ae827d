"""Simulated I2C: a bus routing by 7-bit address to register models, and a TCA9548A model.

``handctl.sim.i2c.SimI2CBus`` is the stable name; the code lives in :mod:`.bus`.
"""

from .bus import ByteDevice, I2CTransaction, RegisterModel, SimI2CBus, wire_clocks

__all__ = ["SimI2CBus", "I2CTransaction", "RegisterModel", "ByteDevice", "wire_clocks"]

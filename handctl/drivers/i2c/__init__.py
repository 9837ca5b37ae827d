"""I2C transport (the :class:`I2CBus` contract of DESIGN.md), the TCA9548A mux selector and GPIO pins.

``handctl.drivers.i2c.I2CBus`` and ``SMBus2Bus`` are the stable names; the code lives in
:mod:`.bus`.
"""

from .bus import I2CBus, SMBus2Bus, check_address, is_nack, transaction_clocks

__all__ = ["I2CBus", "SMBus2Bus", "is_nack", "check_address", "transaction_clocks"]

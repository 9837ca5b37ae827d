"""ST VL6180X time-of-flight proximity sensors over I2C.

* :mod:`.codec`: the register map and bit fields as data, ST's settings, the pure result codec;
* :mod:`.sensor`: :class:`VL6180X`, one sensor (init, ranging, calibration, addressing);
* :mod:`.layout`: :class:`VL6180XLayout`, where each sensor of an array sits;
* :mod:`.driver`: :class:`VL6180XArray`, the ``vl6180x+i2c`` ProximityArray backend;
* :mod:`.buscost`: bus cost of reading an array (the ``bench proximity`` figures).
"""

from .codec import RangeReading, RangeStatus
from .driver import VL6180XArray, VL6180XArrayConfig
from .layout import SensorSlot, VL6180XLayout
from .sensor import VL6180X

__all__ = ["VL6180X", "VL6180XArray", "VL6180XArrayConfig", "VL6180XLayout", "SensorSlot", "RangeReading", "RangeStatus"]

"""The nine objects of the thesis's Table 3.1, as the fakes need them.

``CONTACT[object][digit]`` is the closure (0 open .. 1 closed) at which the object stops
that digit when the grip closes on it: put it into ``world.obstacles`` while the hand is
at the object. Objects of passive grips (glove, keyboard, plate) are not grasped.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

__all__ = ["CONTACT"]

CONTACT: Mapping[str, Mapping[str, float]] = MappingProxyType({
    "cup": {"thumb": 0.45, "index": 0.5, "middle": 0.5, "ring": 0.55, "little": 0.6},
    "fork": {"thumb": 0.7},
    "crisps": {"thumb": 0.55, "index": 0.6, "middle": 0.6},
    "keys": {"thumb": 0.75, "index": 0.7},
    "mouse": {"thumb": 0.6, "middle": 0.45, "ring": 0.5, "little": 0.5, "index": 0.33},
    "spray": {"thumb": 0.55, "ring": 0.6, "little": 0.6, "index": 0.55, "middle": 0.55},
})

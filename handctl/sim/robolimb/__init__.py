"""Robo-Limb firmware emulator (wire level) and ``sim://robolimb``.

:mod:`.firmware` is transport-free (numpy only); :mod:`.bus` (python-can ``virtual``) and
:mod:`.hand` (``sim://robolimb``) import python-can and are loaded only when used.
"""

from .currents import CurrentModel
from .firmware import FirmwareFaults, Obstacle, RoboLimbFirmware
from .profile import PROFILES, EmulationProfile

__all__ = ["RoboLimbFirmware", "FirmwareFaults", "Obstacle", "CurrentModel", "EmulationProfile", "PROFILES"]

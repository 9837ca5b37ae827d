"""Deterministic fakes and wire-level emulators.

Everything here runs on a :class:`~handctl.clock.SimClock` and seeded
``numpy.random.Generator`` s drawn from one explicit :class:`SimWorld`; nothing reads the
wall clock or global random state. Algorithms must not import this package (they see
devices only through :mod:`handctl.interfaces`); tests, examples and the CLI may.
"""

from .world import Contraction, SimSubject, SimWorld

__all__ = ["SimWorld", "SimSubject", "Contraction"]

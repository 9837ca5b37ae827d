"""The single-site sEMG band-power cursor and its multi-stage grasp pipeline (seed 002).

Depends only on :mod:`handctl.types`, :mod:`handctl.interfaces`, :mod:`handctl.clock`
and the grip library (:mod:`handctl.grips`); never on drivers or simulators.
"""

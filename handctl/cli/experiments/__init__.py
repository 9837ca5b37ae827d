"""Experiment harnesses: the seeds' experiments run on backends, for the ``evaluate``/``demo``/``bench`` commands.

Like the CLI, these wire concrete backends (fakes, emulators) to algorithms, so they may
import ``handctl.sim``; algorithm packages never import this package.
"""

"""Emulated SEM Glove bridge firmware; ``sim://semglove`` is the real driver on it."""

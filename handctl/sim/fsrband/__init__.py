"""Emulated FSR band bridge firmware; ``sim://fsrband`` is the real driver on it."""

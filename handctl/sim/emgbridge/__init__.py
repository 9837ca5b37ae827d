"""Emulated EMG bridge firmware behind an emulated serial port (``sim://emgbridge``)."""

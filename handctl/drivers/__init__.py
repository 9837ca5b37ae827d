"""Drivers for real hardware. Each imports its optional dependency lazily, when opened."""

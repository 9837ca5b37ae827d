"""Emulated serial bridges: the shared firmware core, a pyserial port with wire faults, a pty server."""

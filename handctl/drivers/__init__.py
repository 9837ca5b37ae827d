"""Real-hardware backends. Each subpackage imports its own hardware library lazily,
so importing this package (or :mod:`handctl`) loads none of them."""

"""In-process fakes: each implements one interface directly (``sim://<interface>`` URLs)."""

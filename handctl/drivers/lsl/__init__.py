"""Lab Streaming Layer backends (pylsl, extra ``lsl``): stream identity and format checks, inlets."""

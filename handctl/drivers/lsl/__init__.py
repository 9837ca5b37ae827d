"""Lab Streaming Layer: publish any handctl device (:class:`Outlet`), session events
(:class:`MarkerOutlet`), and read streams back as devices (``lsl://`` EMG,
``lsl+fsr://``, ``lsl+proximity://``, ``lsl+pose://``, ``lsl+hand://``). Needs pylsl (extra ``lsl``),
imported only when an outlet or inlet opens. See ``docs/lsl.md``.
"""

from ...recording.layout import StreamLayout, layout_for
from .outlet import SESSION_EVENTS, MarkerOutlet, Outlet, default_source_id, marker_text, parse_marker

__all__ = ["Outlet", "MarkerOutlet", "SESSION_EVENTS", "marker_text", "parse_marker", "default_source_id",
           "StreamLayout", "layout_for"]

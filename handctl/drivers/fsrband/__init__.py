"""``fsrband+serial``: FSR sensor bands behind a serial bridge (:mod:`.codec` messages, :mod:`.driver`)."""

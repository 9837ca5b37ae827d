"""``semglove+serial``: the SEM Glove behind a serial bridge (:mod:`.codec` messages, :mod:`.driver`)."""

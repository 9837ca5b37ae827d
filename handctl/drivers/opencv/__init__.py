"""``opencv://``: cameras through OpenCV (extra ``vision``)."""

"""``t265://``: the Intel RealSense T265 pose tracker (pyrealsense2, extra ``realsense``)."""

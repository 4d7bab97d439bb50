"""Robot deployment simulator: writes realistic robot logs (MCAP, rosbag, Leeds folders) with ground truth."""

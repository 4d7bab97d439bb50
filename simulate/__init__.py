"""Robot deployment simulator: realistic robot logs (MCAP, rosbag, Leeds) with ground truth."""

"""Bags: the MCAP recorder and player, bag I/O (rosbag2 layout), recovery, sequence gaps."""

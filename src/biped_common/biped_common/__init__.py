"""Shared ROS 2 plumbing of the biped nodes: topic names, QoS, parameter declaration, message conversion."""

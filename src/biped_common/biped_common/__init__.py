"""Shared ROS 2 plumbing of the biped nodes: topics, QoS, parameters, message conversion.

Pure (no rclpy): ``topics``, ``dds``, ``conversions``, ``fastcdr`` (CDR bytes <-> messages),
``params`` (parameter specs). ROS: ``qos``, ``params_ros``, ``main_ros``.
"""

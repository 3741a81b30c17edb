"""Readers and writers at the edges: CARMEN, TUM, ROS bags, IMU recordings, sessions."""

"""The message types every layer shares: laser scans, IMU samples, the virtual pose, array aliases.

The bottom of the package graph: it imports numpy and ``freewalk.errors`` only.
"""

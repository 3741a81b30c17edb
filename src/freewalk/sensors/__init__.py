"""Message types shared by every source (sensors, logs, sim), and the live drivers."""

from freewalk.core.messages import ImuSample, ImuSeries, LaserScan

__all__ = ["ImuSample", "ImuSeries", "LaserScan"]

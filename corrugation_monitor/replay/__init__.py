"""Offline replay of recorded runs: the node's evaluation without ROS.

Needs only rosbags, numpy, scipy and matplotlib (and this package); nothing here imports
rclpy. Entry point: ``replay`` (:func:`corrugation_monitor.replay.cli.main`); see
docs/replay.md.
"""

from .reader import DEFAULT_TOPICS, BagSet, ReplayError

__all__ = ["DEFAULT_TOPICS", "BagSet", "ReplayError"]

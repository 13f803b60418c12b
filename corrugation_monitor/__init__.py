"""corrugation_monitor: which short-pitch corrugation wavelength the running conditions promote.

The physics lives in :mod:`corrugation_monitor.model` (numpy and scipy only, no ROS import).
"""

__version__ = "0.1.0"

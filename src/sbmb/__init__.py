"""sbmb: controller for self-balancing reaction-wheel bicycles."""

__version__ = "0.1.0"

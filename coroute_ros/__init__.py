"""coroute_ros: energy-constrained cooperative routing of UAVs and UGVs (Mondal et al.)."""
__version__ = "0.1.0"

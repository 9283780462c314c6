"""rpr_flex_ros: flexible-link n-RPR planar manipulators, simulated and measured."""

__version__ = "0.1.0"

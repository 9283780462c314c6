"""An example controller plugin package for rpr_flex_ros (README.md beside it)."""

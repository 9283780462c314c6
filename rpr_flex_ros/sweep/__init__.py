"""Operating-condition sweeps: a SPEC (YAML) names manipulators, axes over dotted parameter
keys, the run and the metrics; every grid point is one batch simulation, run on a local
process pool or a Dask distributed cluster, stored resumably as Parquet, and reported.

spec    parse and validate a SPEC into points (all checked before any work)
grid    axis values: lists, ranges, centres across the common workspace
task    the work of one point (what a pool or Dask worker runs)
store   resumable columnar store (Parquet parts, consolidated table)
runner  local pool / Dask, progress bar, resume
report  ordering, ratios, crossovers, Markdown summary and figures
"""

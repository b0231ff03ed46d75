"""Experiments a user runs from files: scenarios, campaigns on Dask (and
their worker and report), results folders, plots, the demo and the
command line. The only wing that reads YAML or writes files."""

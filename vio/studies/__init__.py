"""Runs of many inputs and settings: `vio batch` (jobs, executors, tables, plots) and `vio ablate`, over the
pipeline variants of `variants`."""

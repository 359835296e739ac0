"""Trajectory formats, alignment and metrics (ATE, RPE, drift), RTK ground truth, plots."""

"""What the readers' stream checks and the estimator agree on about the input streams."""

# Holding one IMU sample across a longer hole invents motion (0.5 a t^2 of any unmodelled acceleration, growing
# with the square of the hole): the run is split there instead. Shorter holes (dropped samples, a short stall) are
# integrated as the preintegration always does; the visual factors around them absorb the error.
IMU_SPLIT_GAP_S = 0.5

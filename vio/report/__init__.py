"""What a run writes and how it is judged: the output files (`output`), the verdict and health checks, the scores
against ground truth, stage timings and the motion filter's counts."""

"""What runs per frame: the frame loop (`frame_loop`), the backend's child process, image prefetch, the gyro
prior, and one run of one input (`one_run`: a recording, or a feature-track replay in `track_replay`)."""

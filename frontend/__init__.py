"""The runtime frontend: MD-Net, FAST, sampling at corners, the motion filter, KLT, RANSAC, stereo."""

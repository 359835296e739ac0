"""What a run shows a viewer: its records, the thread that hands them on, the Rerun and MCAP writers."""

"""EuRoC / ASL folders: the reader (`reader`), its CSV files, the ground truth, and the writer."""

"""The pipeline and the `vio` command: the top layer, which wires the others together."""

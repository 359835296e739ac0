"""Readers of recordings and labelled images, one sequence interface over them, and the synthetic streets."""

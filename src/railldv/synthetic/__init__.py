"""Synthetic recordings built from the simulators, each returned with its ground truth."""

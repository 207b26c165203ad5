"""Batches of recordings, checkpoints and outputs on disk: the layer with side effects."""

"""One module per stage of the per-recording cleaning and epoching chain."""

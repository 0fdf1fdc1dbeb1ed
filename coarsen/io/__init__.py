"""File formats: the run file (series, spectra, config) and checkpoints. Numerics never open files."""

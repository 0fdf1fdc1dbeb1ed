"""The mode representation: wavenumber grids, the constraint C(t) and initial spectra."""

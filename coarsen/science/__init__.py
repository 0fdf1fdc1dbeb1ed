"""Science: the late-time law of the coarsening (``theory``: the closure of
docs/drift_theory.md) and its fits to a run's series (``drift``)."""

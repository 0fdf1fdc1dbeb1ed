"""Reference implementations kept apart from the engine: independent methods that the tests
and the analysis scripts compare the engine with. Nothing in the engine imports them."""

"""Kernel variants that were measured (issue 8) and did not pay; same contract as rattle.advance."""

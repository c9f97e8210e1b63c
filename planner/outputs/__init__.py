"""Outputs beside plans: OMPL benchmark experiments and their database (:mod:`.bench`), figures
of sweeps and benchmarks (:mod:`.figures`)."""

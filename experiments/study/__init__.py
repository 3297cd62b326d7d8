"""The study engine: a spec's grid of runs, which are missing, computed somewhere."""

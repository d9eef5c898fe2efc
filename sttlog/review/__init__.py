"""Review: the Rerun recording of an analysis (flown, fast and optimal paths, signals)."""

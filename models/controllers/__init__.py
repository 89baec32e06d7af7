"""Controllers of the paper (eqs 8-22) and the classical baseline, as blocks."""

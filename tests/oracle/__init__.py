"""Dense reference oracles (small meshes only): transcriptions of the report's formulas that the
sparse library paths are tested against. Not part of the installed library."""

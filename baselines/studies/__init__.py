"""The studies: one package each (presets, study, report), independent of each other."""

"""Plain data, no I/O: maps, scans, bound models, selections, angles and input limits."""

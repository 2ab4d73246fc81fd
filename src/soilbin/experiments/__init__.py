"""Virtual experiments built on the engine: bed preparation, the subsoiling pass, and the
calibration tests (lifting-cylinder pile, packing density)."""

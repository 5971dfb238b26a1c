"""Data at rest: table schemas, the run directory (paths, manifest, lock) and the published format."""

"""The lowest layer: errors, atomic writes, the experiment's names, progress lines and the pinned numerics."""

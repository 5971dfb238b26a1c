"""The robot and its props as MJCF: assets, the generator, postures, tools and objects, the eye, a run's catalog."""

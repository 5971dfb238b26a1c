"""The physics of a trial: scenes, the mink controller, actions, noise, reach, trials, trajectories, tool families."""

"""What the robot sees: view plans, gaze, silhouettes from the left eye and their 13 descriptors."""

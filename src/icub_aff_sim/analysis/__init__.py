"""The simulator held against the robot, and the results shown: fidelity, figures, tables, the report."""

"""The affordance network and what is measured with it: rows, network, metrics, experiments, transfer, golden files."""

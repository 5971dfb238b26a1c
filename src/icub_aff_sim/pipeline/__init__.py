"""What runs many trials or views and writes them: campaigns, executors, signals, imagination, replay, reproduce."""

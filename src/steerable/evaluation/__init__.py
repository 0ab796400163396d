"""The test protocol: scenario files, orders of sub-goals, controllers (the BFS oracle among them), evaluation."""

"""Benchmarking: the paper protocol runner, OMPL side by side, and the map generators."""

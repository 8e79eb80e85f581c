"""Sampling-based planners: one RRT* engine, its samplers, smoothing and metrics."""

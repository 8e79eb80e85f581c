"""A simulated MAVLink autopilot for tests and for users' own tests."""

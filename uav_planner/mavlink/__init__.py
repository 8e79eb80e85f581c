"""MAVLink mission items and the mission-protocol client."""

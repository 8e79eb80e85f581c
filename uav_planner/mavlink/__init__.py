"""MAVLink mission items, the mission-protocol client, and the link helpers both sides share.

``mission_type`` is a MAVLink 2 extension field, so MAVLink 2 is selected here, once, before any
module of this package imports pymavlink's ``mavutil`` (which reads ``MAVLINK20`` on import).
"""

from __future__ import annotations

import os

os.environ["MAVLINK20"] = "1"

"""The MAVLink mission-protocol client, the upload of a plan, and the shared link helpers.

The upload makes the plan's last safety check; the link helpers are shared by the client and the
simulated vehicle. The items themselves are domain types
(:mod:`uav_planner.mission`, :mod:`uav_planner.items`, :mod:`uav_planner.vocabulary`).

``mission_type`` is a MAVLink 2 extension field, so MAVLink 2 is selected here, once, before any
module of this package imports pymavlink's ``mavutil`` (which reads ``MAVLINK20`` on import).
"""

from __future__ import annotations

import os
import sys

os.environ["MAVLINK20"] = "1"

_mavutil = sys.modules.get("pymavlink.mavutil")
if _mavutil is not None and _mavutil.mavlink.WIRE_PROTOCOL_VERSION != "2.0":
    # pymavlink was imported (as MAVLink 1) before this package: load the dialect again as MAVLink 2.
    _mavutil.set_dialect(_mavutil.current_dialect)

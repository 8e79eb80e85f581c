"""The MAVLink mission-protocol client, the upload of a plan, and the shared link helpers.

The upload makes the plan's last safety check; the link helpers are shared by the client and the
simulated vehicle. The items themselves are domain types
(:mod:`uav_planner.mission`, :mod:`uav_planner.items`, :mod:`uav_planner.vocabulary`).

``mission_type`` is a MAVLink 2 extension field. Every link this package opens gets a MAVLink 2
codec of its own (:func:`~.wire.open_link`), so importing it leaves pymavlink's process-wide
dialect, and the ``MAVLINK20`` variable, as they were.
"""

from __future__ import annotations

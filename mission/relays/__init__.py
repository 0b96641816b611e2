"""Relays mission (Chapter 3): ground sensors sense targets while aerial relays keep them connected.

Shared pieces: :mod:`~mission.relays.obstacles` (world geometry: convex polygonal obstacles,
target regions, workspace, base), :mod:`~mission.relays.observe` (mocap tracking, RSS),
:mod:`~mission.relays.vehicle_control` (rover and quadrotor relay through MAVLink).
Section 3.1: :mod:`~mission.relays.potential` (controllers (3.5)-(3.14), Algorithm 3.1),
participants :mod:`~mission.relays.sensor` and :mod:`~mission.relays.single_relay`, the
monitor :mod:`~mission.relays.monitor` (summary, :mod:`~mission.relays.plots`).
"""

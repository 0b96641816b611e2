"""Relays mission (Chapter 3): ground sensors sense targets while aerial relays keep them connected.

Shared pieces: :mod:`~mission.relays.obstacles` (world geometry: convex polygonal obstacles,
target regions, workspace, base); the vehicles are flown and observed through
:mod:`mission.kit` (mocap and RSS trackers, the rover driver, the relay's offboard flight).
Section 3.1: :mod:`~mission.relays.potential` (controllers (3.5)-(3.14), Algorithm 3.1),
participants :mod:`~mission.relays.sensor` and :mod:`~mission.relays.single_relay`, the
monitor :mod:`~mission.relays.monitor` (summary, :mod:`~mission.relays.plots`).
"""

"""The flight kit: what every mission stands on to observe and fly its vehicles.

A mission imports the participant SDK (:mod:`bridge.participant`) and this kit, never
another mission's package. One concern a module:

* :mod:`~mission.kit.link`: :class:`~mission.kit.link.OffboardLink`, a vehicle's MAVLink
  client with its arm/OFFBOARD handshake and frame pump; :data:`~mission.kit.link.MISSION_SYSID`;
* :mod:`~mission.kit.flight`: :class:`~mission.kit.flight.OffboardFlight`, arm, climb and
  fly a quadrotor by desired acceleration;
* :mod:`~mission.kit.rover`: :class:`~mission.kit.rover.RoverDriver`, a ground rover by
  acceleration and turn rate;
* :mod:`~mission.kit.minimum_jerk`: minimum-jerk moves (2.24)-(2.31);
* :mod:`~mission.kit.inversion`: dynamic inversion (2.46)-(2.50) and its limits;
* :mod:`~mission.kit.holds`: altitude and position holds, (2.51);
* :mod:`~mission.kit.bodies`: mocap and RSS trackers; :mod:`~mission.kit.differentiator`:
  velocity and acceleration from mocap positions (Sec. 2.6.2);
* :mod:`~mission.kit.handoff`: the hand-off between chained phases (wait for a phase
  event, fail with a failed one, publish one's own).
"""

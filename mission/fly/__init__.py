"""Flying missions: the kinematic vehicle, the MAVLink autopilot, the mission protocol, the link, upload."""

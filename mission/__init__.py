"""MAVLink missions, vehicles, logs and the command line."""

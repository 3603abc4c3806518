"""Building missions: MAVLink items, beacon broadcast commands, sorties and fence."""

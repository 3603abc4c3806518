"""Mission file formats: .plan, .waypoints, GeoJSON."""

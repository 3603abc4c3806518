"""GeoJSON in and out, validation and the local metric frame."""

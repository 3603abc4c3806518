"""Metric geometry only: cells, connectivity graph, global planners, local patterns, metrics."""

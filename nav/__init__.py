"""Navigation on occupancy maps: costmap inflation, global planners, DWA, simulation."""

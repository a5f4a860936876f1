"""Semantic labels: loading, transforming through a calibration, queries and export."""

"""Synthetic data with known truth: players and strokes (``players``), putting videos
(``video``), recordings of strokes in a row (``recording``) and study folders (``study``).
Tests and the demo use it.
"""

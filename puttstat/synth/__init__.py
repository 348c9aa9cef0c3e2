"""Synthetic data with known truth: players and strokes (``players``), putting videos
(``video``), phone-like recordings with a marker of any hue (``phone``), recordings of strokes in
a row (``recording``) and study folders (``study``).
Tests and the demo use it.
"""

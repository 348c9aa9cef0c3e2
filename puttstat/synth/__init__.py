"""Synthetic data with known truth: players and strokes (``players``), putting videos
(``video``), phone-like recordings with a marker of any hue (``phone``), recordings of strokes in
a row (``recording``), study folders (``study``), player populations drawn inside Table 2's ranges
(``populations``), the attribution harnesses (``evaluation``) and oracle rules knowing a population's
truth (``oracle``).
Tests and the demo use it.
"""

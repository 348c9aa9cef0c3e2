"""Synthetic cases with known truth for every microcal task (one module per task:
``focus``, ``colour``, ``matching``, ``points``, ``distortion``, ``camera``)."""

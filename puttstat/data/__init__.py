"""Data shipped with puttstat: the golf paper's Table 2 and the solved synthetic players."""

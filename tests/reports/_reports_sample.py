"""A small document with every kind of block and hostile text, shared by the report tests."""
import numpy as np
import pandas as pd

from reports import Document, Figure, Note, Paragraph, Section, Table
from reports.style import figure, style

HOSTILE = 'Quotes "x" \' backslash \\ hash #1 star * under _ dollar $x$ at @ <b>bold</b> [a] `c` ~ é 漢'


def sample_document(n_figures: int = 2, n_rows: int = 5) -> Document:
    with style():
        figures = []
        for k in range(n_figures):
            fig, ax = figure()
            t = np.linspace(0, 1, 50)
            ax.plot(t, np.sin(2 * np.pi * (k + 1) * t), label="curve")
            ax.set_xlabel("t (s)")
            ax.legend()
            figures.append(Figure.from_matplotlib(fig, f"Figure caption {k}: a sine of frequency {k + 1} Hz."))
    table = Table(pd.DataFrame({"name": [f"row {i}" for i in range(n_rows)], "value": np.arange(n_rows) / 3,
                                "missing": [np.nan] * n_rows}), "A table of thirds, from arange.")
    return Document(f"Report title {HOSTILE}", subtitle="a subtitle",
                    metadata={"version": "0.1.0", "seed": 7, "note": HOSTILE},
                    sections=[Section("Data summary", [Paragraph(HOSTILE), table, *figures[:1]]),
                              Section("Details", [Section("Nested part", figures[1:]),
                                                  Note("Absent: nothing was saved for this part.")])])

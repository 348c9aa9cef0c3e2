"""The summary a report opens with: for each part, the result with its uncertainty, the
comparison that matters and a verdict against a tolerance the reader may set.

An application declares a :class:`Criterion` per part (what is judged, which way, the default
tolerance and the values a tolerance may take), measures a :class:`Check` per part and
builds the section with :func:`summary_section`; :func:`parse_tolerances` reads
``PART=VALUE`` settings (a command line's repeated ``--tolerance``) against the criteria.

Examples
--------
>>> crit = {"fit": Criterion("fit", "median MSE (cm²)", "max", 1.0)}
>>> tol = parse_tolerances(["fit=0.5"], crit)
>>> check = Check("fit", "trial fits", "median MSE 0.77 cm²", "IQR 0.70-0.81", "the paper's target 0.80", 0.77)
>>> check.verdict(crit["fit"], tol["fit"])
'fail'
>>> sec = summary_section([check], crit, tol)
>>> sec.title, sec.blocks[1].frame["verdict"].tolist()
('Summary', ['fail'])
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

from .document import Paragraph, Section, Table

__all__ = ["Criterion", "Check", "parse_tolerances", "summary_section", "PASS", "FAIL", "NOT_JUDGED"]

#: the verdicts
PASS, FAIL, NOT_JUDGED = "pass", "fail", "not judged"


@dataclass(frozen=True)
class Criterion:
    """What a part's verdict judges.

    Attributes
    ----------
    key : str
        The part's name in ``PART=VALUE``.
    quantity : str
        What is compared with the tolerance, with its unit ("mean CIEDE2000").
    direction : str
        ``"max"``: passes at or below the tolerance; ``"min"``: at or above it.
    default : float
        The tolerance unless the reader sets one.
    low, high : float
        The tolerances that make sense (a rate lies in [0, 1]); ``low`` excluded when 0 for a ``max``.
    """

    key: str
    quantity: str
    direction: str
    default: float
    low: float = 0.0
    high: float = math.inf

    def __post_init__(self) -> None:
        if self.direction not in ("max", "min"):
            raise ValueError(f"direction: expected 'max' or 'min', got {self.direction!r}")

    def text(self, tolerance: float) -> str:
        """The rule in words: ``mean CIEDE2000 <= 3``.

        Parameters
        ----------
        tolerance : float

        Returns
        -------
        str
        """
        return f"{self.quantity} {'≤' if self.direction == 'max' else '≥'} {tolerance:g}"


@dataclass
class Check:
    """One part of the summary, measured.

    Attributes
    ----------
    key : str
        Its :class:`Criterion`'s key.
    part : str
        What the row is about ("attribution", "colour correction (trimmed)").
    result : str
        The result, in words with its value.
    uncertainty : str
        How sure: an interval, a standard error, the spread over runs.
    comparison : str
        Against what it is judged: the paper's method, the reference, the best baseline.
    value : float or None
        The quantity judged; None or NaN when it cannot be (the verdict is "not judged").
    why_not : str
        Why it is not judged, when ``value`` is missing.
    """

    key: str
    part: str
    result: str
    uncertainty: str
    comparison: str
    value: float | None
    why_not: str = ""

    def verdict(self, criterion: Criterion, tolerance: float) -> str:
        """``"pass"``, ``"fail"`` or ``"not judged"`` (no value).

        Parameters
        ----------
        criterion : Criterion
        tolerance : float

        Returns
        -------
        str
        """
        if self.value is None or not math.isfinite(float(self.value)):
            return NOT_JUDGED
        ok = self.value <= tolerance if criterion.direction == "max" else self.value >= tolerance
        return PASS if ok else FAIL


def parse_tolerances(items: Sequence[str] | None, criteria: Mapping[str, Criterion]) -> dict[str, float]:
    """The tolerance of every part: the defaults, replaced by ``PART=VALUE`` settings.

    Parameters
    ----------
    items : sequence of str, optional
        ``["colour=2.5", "match=1"]``; a part set twice keeps the last value.
    criteria : mapping of str to Criterion

    Returns
    -------
    dict of str to float

    Raises
    ------
    ValueError
        ``tolerance: ...`` naming the setting: not ``PART=VALUE``, an unknown part, not a
        number, or outside the part's range.

    Examples
    --------
    >>> parse_tolerances(["x=2"], {"x": Criterion("x", "error", "max", 1.0)})
    {'x': 2.0}
    >>> parse_tolerances(["y=2"], {"x": Criterion("x", "error", "max", 1.0)})
    Traceback (most recent call last):
    ...
    ValueError: tolerance: 'y=2': unknown part 'y' (parts: x)
    """
    out = {k: c.default for k, c in criteria.items()}
    for item in items or ():
        key, sep, text = str(item).partition("=")
        key = key.strip()
        if not sep or not key or not text.strip():
            raise ValueError(f"tolerance: {item!r}: expected PART=VALUE (parts: {', '.join(criteria)})")
        if key not in criteria:
            raise ValueError(f"tolerance: {item!r}: unknown part {key!r} (parts: {', '.join(criteria)})")
        try:
            value = float(text)
        except ValueError:
            raise ValueError(f"tolerance: {item!r}: {text.strip()!r} is not a number") from None
        c = criteria[key]
        low_ok = value > c.low if (c.direction == "max" and c.low == 0) else value >= c.low
        if not (math.isfinite(value) and low_ok and value <= c.high):
            bound = f"above {c.low:g}" if c.direction == "max" and c.low == 0 else f"at least {c.low:g}"
            top = "" if math.isinf(c.high) else f" and at most {c.high:g}"
            raise ValueError(f"tolerance: {item!r}: {c.quantity} tolerance must be {bound}{top}")
        out[key] = value
    return out


def summary_section(checks: Sequence[Check], criteria: Mapping[str, Criterion], tolerances: Mapping[str, float],
                    *, how_to_set: str = "", intro: str = "", source: str = "") -> Section:
    """The "Summary" section: a verdict count, one row per check, and the tolerances used.

    Parameters
    ----------
    checks : sequence of Check
    criteria : mapping of str to Criterion
    tolerances : mapping of str to float
        From :func:`parse_tolerances`.
    how_to_set : str
        How the reader sets a tolerance ("puttstat report ... --tolerance PART=VALUE").
    intro : str
        A sentence before the count (what the report is of).
    source : str
        Where the numbers come from, for the table's caption ("each result.json").

    Returns
    -------
    Section
    """
    import pandas as pd  # a summary is a table

    rows, verdicts = [], []
    for c in checks:
        crit = criteria[c.key]
        v = c.verdict(crit, tolerances[c.key])
        verdicts.append(v)
        result = c.result + (f" (not judged: {c.why_not})" if v == NOT_JUDGED and c.why_not else "")
        rows.append({"part": c.part, "result": result, "how sure": c.uncertainty, "compared with": c.comparison,
                     "tolerance": crit.text(tolerances[c.key]), "verdict": v})
    judged = [v for v in verdicts if v != NOT_JUDGED]
    count = (f"{judged.count(PASS)} of {len(judged)} judged parts pass their tolerance"
             + (f" ({', '.join(c.part for c, v in zip(checks, verdicts) if v == FAIL)} fail)"
                if FAIL in judged else "") + (f"; {len(verdicts) - len(judged)} not judged" if
                                                len(judged) < len(verdicts) else "") + ".")
    used = sorted({c.key for c in checks})
    defaults = "; ".join(f"{k}: {criteria[k].text(tolerances[k])}"
                         + ("" if tolerances[k] == criteria[k].default else f" (default {criteria[k].default:g})")
                         for k in used)
    return Section("Summary", [
        Paragraph(" ".join(t for t in (intro, count) if t)),
        Table(pd.DataFrame(rows, columns=["part", "result", "how sure", "compared with", "tolerance", "verdict"]),
              "Each part's result, how sure it is, what it is compared with, and its verdict against the "
              "tolerance (details in the sections that follow; metadata in the appendix)"
              + (f", from {source}." if source else "."), wrap=True),
        Paragraph(f"Tolerances used: {defaults}." + (f" Set one with {how_to_set}." if how_to_set else ""))])

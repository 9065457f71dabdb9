"""The minimum-evidence rule as a claims row applies it (claims.judges._row; the rule itself: stats.evidence_verdict)."""

from fluidbench.analysis.claims import NOT_MEASURED
from fluidbench.analysis.claims.judges import _row


def test_too_little_evidence_says_what_the_numbers_alone_would_give():
    row = _row("efficient_first", "fluid", "holds", "1.5x faster", counts=[3, 12])
    assert row["verdict"] == "inconclusive (n = 3)"
    assert row["evidence"].startswith("too little evidence (")
    assert "; on these numbers alone the verdict would read 'holds'; 1.5x faster" in row["evidence"]


def test_a_row_with_nothing_measured_and_too_little_evidence_claims_no_reading():
    row = _row("efficient_first", "fluid", NOT_MEASURED, "no comparison", counts=[3, 12])
    assert row["verdict"] == "inconclusive (n = 3)"
    assert "would read" not in row["evidence"] and row["evidence"].endswith("; no comparison")


def test_enough_evidence_leaves_verdict_and_evidence_alone():
    row = _row("efficient_first", "fluid", "holds", "1.5x faster", counts=[10, 10])
    assert (row["verdict"], row["evidence"]) == ("holds", "1.5x faster")

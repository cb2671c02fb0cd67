"""Every validation row against its published reference (the numbers of docs/validation.md)."""
import pytest

from freeplay_app.validation import ROWS, run_rows

ISSUE_ROWS = ["airfoil-flutter-speed", "airfoil-flutter-speed-free", "airfoil-lco-6.453", "airfoil-lco-10.3",
              "airfoil-lco-17.447", "method-identity", "homogeneity", "df-vs-time-domain"]


def test_issue_rows_exist():
    assert set(ISSUE_ROWS) <= set(ROWS)


@pytest.mark.slow
def test_all_rows_pass():
    rows = run_rows()
    failed = [(r.name, r.value, r.reference) for r in rows if not r.passed]
    assert not failed
    assert {r.name for r in rows} >= set(ISSUE_ROWS)

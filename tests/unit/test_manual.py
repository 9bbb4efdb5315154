"""The generated manual pages are current: docs/keys.md, the README's and docs' tables."""

from __future__ import annotations

import re

from gpfem_fenicsx import manual
from gpfem_fenicsx.case.keys import attribute_docs, key_reference


def test_the_generated_pages_are_current():
    """``gpfem docs`` rewrites them: run it after changing the schema, a case's description,
    ``references/headline.json`` or ``references/cases.json``."""
    assert manual.stale() == []


def test_every_key_of_the_reference_has_a_meaning_and_the_allowed_values_it_checks():
    rows = [line for line in key_reference().splitlines() if line.startswith("| `")]
    assert len(rows) > 100
    undocumented = [row.split("|")[1].strip() for row in rows if row.rstrip().endswith("|  |")]
    assert undocumented == []
    by_key = {row.split("|")[1].strip(" `"): row for row in rows}
    assert "`least-squares`" in by_key["remeshing.mapping"]
    assert "`u-p'-pw`" in by_key["formulation"]
    assert "`adhesion`" in by_key["contact.bodies.<i>.friction"]
    assert "`implicit`" in by_key["material.integration"]


def test_attribute_docs_reads_shared_entries_and_continuation_lines():
    class Example:
        """Summary.

        Attributes:
            a, b: the two
                sides (m).
            c: one more.
        """

    assert attribute_docs(Example) == {"a": "the two sides (m).", "b": "the two sides (m).",
                                       "c": "one more."}  # fmt: skip


def test_the_readme_is_a_manual_of_about_150_lines_with_working_links():
    text = manual.README.read_text()
    assert len(text.splitlines()) <= 160
    for target in re.findall(r"\]\(([^)#]+)", text):
        assert (manual.ROOT / target).is_file(), target

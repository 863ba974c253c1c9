"""docs/blocks/dynamics.md carries the current variable table."""

from pathlib import Path

from rpo.blocks.dynamics import SPEC

DOC = Path(__file__).resolve().parents[3] / "docs" / "blocks" / "dynamics.md"


def test_doc_contains_the_current_variable_table():
    text = DOC.read_text()
    table = text.split("<!-- table:begin -->\n", 1)[1].split("\n<!-- table:end -->", 1)[0]
    assert table == SPEC.markdown_table(), "docs/blocks/dynamics.md is stale: paste SPEC.markdown_table()"

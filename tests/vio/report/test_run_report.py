"""report.json's schema in docs/ is the one generated from the report's records."""

from __future__ import annotations

import json

from mdvio.vio.report.run_report import report_schema
from tests.helpers import REPO


def test_docs_schema_is_generated_from_the_records():
    committed = json.loads((REPO / "docs" / "report.schema.json").read_text())
    assert committed == report_schema(), "regenerate: python -m mdvio.vio.report.run_report > docs/report.schema.json"

"""docs/results.md's generated tables are their records' (benchmarks/results_page.py)."""

from __future__ import annotations

import importlib.util

import pytest
from conftest import ROOT


def results_page():
    spec = importlib.util.spec_from_file_location("results_page",
                                                  ROOT / "benchmarks" / "results_page.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_results_page_tables_are_their_records():
    page = results_page()
    current = page.PAGE.read_text()
    assert page.BLOCK.search(current), "the page holds no generated table"
    assert page.rendered(current) == current, \
        "docs/results.md is out of date with its records: run python benchmarks/results_page.py"
    for path in page.pages()[1:]:  # the investigations' pages, where they hold blocks
        text = path.read_text()
        assert page.rendered(text, path.name) == text, \
            f"{path} is out of date with its records: run python benchmarks/results_page.py"


def test_a_table_edited_by_hand_or_unknown_is_found():
    page = results_page()
    current = page.PAGE.read_text()
    block = page.BLOCK.search(current)
    edited = current.replace(block["body"], block["body"].replace("|", "| x", 1), 1)
    assert page.rendered(edited) == current  # the record's table comes back
    unknown = current.replace(f"<!-- results: {block['name']} -->", "<!-- results: nothing -->", 1)
    with pytest.raises(KeyError, match="'nothing' is not one of"):
        page.rendered(unknown)

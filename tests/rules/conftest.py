"""Shared fixtures of the rules tests: a small vocabulary and a hand-written rule set."""

import pytest

from rules import Rule


@pytest.fixture(scope="session")
def scenes() -> tuple[str, ...]:
    return ("bedroom", "conference", "office", "parlor")


@pytest.fixture(scope="session")
def elements() -> tuple[str, ...]:
    return ("wall", "floor", "bed", "chair", "table", "board", "bookshelf", "sofa")


@pytest.fixture(scope="session")
def hand_rules() -> tuple[Rule, ...]:
    """Parlor's elements (chair, table, sofa) vs office's (chair, table, board, bookshelf)."""
    return (
        Rule({"board"}, "office", 0.15, 0.90, 3.0),
        Rule({"bookshelf"}, "office", 0.12, 0.80, 2.7),
        Rule({"chair", "table"}, "office", 0.20, 0.60, 1.5),
        Rule({"sofa"}, "parlor", 0.10, 0.70, 2.5),
        Rule({"chair", "table"}, "parlor", 0.10, 0.55, 1.4),
        Rule({"bed"}, "bedroom", 0.20, 1.00, 4.0),
    )

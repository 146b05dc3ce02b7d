"""Shared fixtures. Tests read real recordings from ../shared/data (MOCAPFILL_DATA overrides);
without them the suite fails rather than skips, so a green run always means real data ran."""

from __future__ import annotations

import csv
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("MOCAPFILL_DATA", ROOT.parent / "shared" / "data"))


@pytest.fixture(scope="session")
def data() -> Path:
    if not (DATA / "MANIFEST.tsv").exists():
        pytest.fail(f"real test data not found at {DATA} (set MOCAPFILL_DATA)")
    return DATA


@pytest.fixture(scope="session")
def manifest(data) -> dict[str, dict[str, str]]:
    with open(data / "MANIFEST.tsv", newline="") as fh:
        return {row["file"]: row for row in csv.DictReader(fh, delimiter="\t")}

"""Trajectories and result rows are bit-for-bit those recorded in tests/data.

The hashes pin behaviour across refactors (see ``tests/golden.py``). A change
that is meant to alter trajectories re-records them, bumps the env version and
says so in the changelog.
"""

from __future__ import annotations

import json
import sys

import pytest

from tests import golden

STORED = json.loads(golden.DATA.read_text())


@pytest.mark.parametrize(("name", "fields", "steps"), golden.ENV_CASES)
def test_env_trajectory_matches_recorded_hash(name, fields, steps):
    assert golden.env_case_hash(fields, steps) == STORED[name]


def test_vector_env_trajectory_matches_recorded_hash():
    assert golden.vector_case_hash() == STORED["vector-3x(2x5)"]


def test_tiny_presets_rows_match_recorded_hashes():
    pytest.importorskip("torchrl")
    got = golden.preset_hashes([sys.executable, "-m", "baselines", "run"])
    want = {k: v for k, v in STORED.items() if k.startswith("preset:")}
    assert got == want

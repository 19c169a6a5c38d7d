"""Every row of the bad-input table (scripts/bad_inputs.py, pasted into docs/errors.md)
gives exit code 2 and a message naming the key, the value and what is allowed, with no
traceback."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location(
    "bad_inputs", Path(__file__).resolve().parents[2] / "scripts" / "bad_inputs.py")
bad_inputs = importlib.util.module_from_spec(_spec)
sys.modules["bad_inputs"] = bad_inputs  # dataclasses look their module up
_spec.loader.exec_module(bad_inputs)


@pytest.fixture(scope="module")
def beds(tmp_path_factory):
    return bad_inputs.prepared_beds(tmp_path_factory.mktemp("beds"))


@pytest.mark.parametrize("case", bad_inputs.CASES, ids=[c.what for c in bad_inputs.CASES])
def test_bad_input_is_explained(case, beds, tmp_path):
    r = bad_inputs.run_case(case, tmp_path, beds)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr
    for fragment in case.expect:
        assert fragment in r.stderr, (fragment, r.stderr)


def test_docs_hold_every_row():
    doc = (Path(__file__).resolve().parents[2] / "docs" / "errors.md").read_text()
    for case in bad_inputs.CASES:
        assert f"## {case.what}\n" in doc

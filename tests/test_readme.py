"""The README's snippets run as printed (a newcomer's first contact with the toolkit)."""
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parent.parent / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)


@pytest.mark.parametrize("i", [0, 1], ids=["two-spheres", "one-sphere-on-floor"])
def test_small_snippets_run_and_close_their_ledger(i):
    ns = {}
    exec(BLOCKS[i], ns)
    # both scenes exchange well under a joule; the ledgers close to the engines' accuracy
    # (softdem: O(dt^2) integrator error of one damped contact; ed_bed: round-off)
    assert abs(ns["sim"].ledger.residual) < (1e-5 if i == 0 else 1e-15)


@pytest.mark.slow
def test_paper_bed_snippet_runs():
    exec(BLOCKS[2], {})

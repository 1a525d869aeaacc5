"""Inputs the fuzzer once crashed on (fuzz/regressions/<target>-*): each now gives a result or a
KdsmError, through the same targets `make fuzz` runs."""
import sys
from pathlib import Path

import pytest

FUZZ = Path(__file__).resolve().parent.parent / "fuzz"
sys.path.insert(0, str(FUZZ))

from targets import TARGETS  # noqa: E402

CASES = sorted((FUZZ / "regressions").glob("*-*"))


@pytest.mark.parametrize("path", CASES, ids=[p.name for p in CASES])
def test_fuzz_regression(path):
    TARGETS[path.name.split("-", 1)[0]](path.read_bytes())


def test_seeds_pass_through_the_targets(tmp_path):
    from seeds import write_seeds

    for target, d in write_seeds(tmp_path).items():
        for f in sorted(d.iterdir()):
            TARGETS[target](f.read_bytes())

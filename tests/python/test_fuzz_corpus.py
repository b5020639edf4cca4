"""Every input of the fuzz corpora (tests/fuzz/corpus: the seeds and each regression a fuzzer
found) replayed through the Python harnesses of tests/fuzz/fuzz_python.py, without the fuzzer:
each must end inside its harness's contract (see that file). The C++ harnesses' regressions are
GoogleTest cases (tests/cpp)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

FUZZ = Path(__file__).resolve().parents[1] / "fuzz"
pytest.importorskip("atheris")


def _harnesses():
    spec = importlib.util.spec_from_file_location("fuzz_python", FUZZ / "fuzz_python.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("fuzz_python", module)
    spec.loader.exec_module(module)
    return module.HARNESSES


INPUTS = sorted((h, p) for h in ("setup", "bag", "messages") for p in (FUZZ / "corpus" / h).iterdir())


@pytest.mark.parametrize(("harness", "path"), INPUTS, ids=[f"{h}/{p.name}" for h, p in INPUTS])
def test_corpus_input_stays_inside_the_contract(harness, path):
    _harnesses()[harness](path.read_bytes())

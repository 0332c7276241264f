"""Every study script behind the docs' tables imports and describes itself (the runs are `make smoke`)."""

import importlib
import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # studies/ is a top-level folder beside src/

from studies import STUDIES  # noqa: E402


@pytest.mark.parametrize("name", sorted(STUDIES))
def test_study_imports_and_has_main(name):
    mod = importlib.import_module(f"studies.{name}")
    assert callable(mod.main) and callable(mod.run)
    assert mod.__doc__ and len(mod.__doc__.strip()) > 40

"""Every committed generated file matches its single source of truth (make generate)."""

from beearm import codegen


def test_generated_files_are_current():
    stale = codegen.stale()
    assert not stale, f"stale generated files (run `make generate`): {stale}"


def test_generators_produce_something():
    assert codegen.all_files(), "no generated files registered"

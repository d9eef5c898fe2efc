"""The test suite (a package, so that tests/pipelines never shadows the pipelines package)."""

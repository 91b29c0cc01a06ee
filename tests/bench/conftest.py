"""Fixtures of the benchmark tests: the load-test tests' (imported, not copied)."""

from tests.load_tests.conftest import (  # noqa: F401 - fixtures re-exported
    load_service,
    scene_shards,
    service,
    tiny_checkpoint,
)

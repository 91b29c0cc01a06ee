import pytest

from tests.synthetic import write_synthetic_shards


@pytest.fixture(scope="module")
def shards(tmp_path_factory):
    """120 synthetic highway windows (84 train, 18 val, 18 test) as a shard folder."""
    return write_synthetic_shards(tmp_path_factory.mktemp("syn") / "sim", n=120)

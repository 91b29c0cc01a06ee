"""Load tools refuse any target that is not this machine's loopback."""

from __future__ import annotations

import pytest

from load_tests.grpc_stream_client import StreamLoadConfig
from load_tests.loopback import require_loopback_host, require_loopback_target, require_loopback_url
from load_tests.rest_client import RestLoadConfig


@pytest.mark.parametrize("host", ["127.0.0.1", "127.3.4.5", "::1", "[::1]", "localhost", "LOCALHOST"])
def test_loopback_hosts_pass(host):
    assert require_loopback_host(host) == host


@pytest.mark.parametrize("host", ["0.0.0.0", "10.0.0.1", "192.168.1.2", "example.com", "localhost.example.com", ""])
def test_other_hosts_are_refused(host):
    with pytest.raises(ValueError, match="not a loopback address"):
        require_loopback_host(host)


def test_urls_and_grpc_targets():
    assert require_loopback_url("http://127.0.0.1:8000/") == "http://127.0.0.1:8000"
    with pytest.raises(ValueError, match="must look like http"):
        require_loopback_url("127.0.0.1:8000")
    with pytest.raises(ValueError, match="not a loopback"):
        require_loopback_url("http://8.8.8.8:80")
    assert require_loopback_target("[::1]:50051") == "[::1]:50051"
    with pytest.raises(ValueError, match="HOST:PORT"):
        require_loopback_target("127.0.0.1")
    with pytest.raises(ValueError, match="not a loopback"):
        require_loopback_target("example.com:50051")


def test_load_configs_refuse_remote_targets():
    with pytest.raises(ValueError, match="not a loopback"):
        RestLoadConfig("http://example.com:8000")
    with pytest.raises(ValueError, match="not a loopback"):
        StreamLoadConfig("10.1.2.3:50051")

"""TLS, mutual TLS, bearer tokens and per-client rate limits against the real servers: a
self-signed CA generated here, real httpx and grpc clients on loopback."""

from __future__ import annotations

import datetime
import ipaddress
import os
import ssl
import time
from dataclasses import dataclass
from pathlib import Path

import grpc
import httpx
import pytest
from grpc_health.v1 import health_pb2, health_pb2_grpc

from service._proto import forecaster_pb2_grpc as pb_grpc
from service._proto import grpc_predict_v2_pb2 as v2
from service._proto import grpc_predict_v2_pb2_grpc as v2_grpc
from service.security import RateLimiter, TokenStore, bearer_token
from tests.service.conftest import GRPC_OPTIONS, make_settings, start_in_thread, stop_service
from tests.service.scenes import highway_request
from tests.service.test_grpc_server import request_message, stream_frames

x509 = pytest.importorskip("cryptography.x509")
from cryptography.hazmat.primitives import hashes, serialization  # noqa: E402
from cryptography.hazmat.primitives.asymmetric import ec  # noqa: E402
from cryptography.x509.oid import NameOID  # noqa: E402

TOKEN_A, TOKEN_B = "token-a-7f3c9e1b2d", "token-b-0a6e5c4f8b"


# ---- a throw-away PKI ---------------------------------------------------------------------------
@dataclass
class Pki:
    ca: Path
    server_cert: Path
    server_key: Path
    client_cert: Path
    client_key: Path
    rogue_cert: Path  # signed by another CA
    rogue_key: Path


def _name(cn: str) -> x509.Name:
    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn)])


def _issue(subject: str, issuer_key, issuer_name, *, ca: bool = False, server: bool = False):
    key = ec.generate_private_key(ec.SECP256R1())
    now = datetime.datetime.now(datetime.timezone.utc)
    builder = (x509.CertificateBuilder().subject_name(_name(subject))
               .issuer_name(issuer_name or _name(subject)).public_key(key.public_key())
               .serial_number(x509.random_serial_number())
               .not_valid_before(now - datetime.timedelta(minutes=5))
               .not_valid_after(now + datetime.timedelta(days=1))
               .add_extension(x509.BasicConstraints(ca=ca, path_length=None), critical=True))
    if server:
        builder = builder.add_extension(x509.SubjectAlternativeName(
            [x509.DNSName("localhost"), x509.IPAddress(ipaddress.ip_address("127.0.0.1"))]), critical=False)
    return key, builder.sign(issuer_key or key, hashes.SHA256())


def _write(folder: Path, name: str, key, cert) -> tuple[Path, Path]:
    cert_path, key_path = folder / f"{name}.crt", folder / f"{name}.key"
    cert_path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    key_path.write_bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                           serialization.NoEncryption()))
    return cert_path, key_path


@pytest.fixture(scope="module")
def pki(tmp_path_factory) -> Pki:
    folder = tmp_path_factory.mktemp("pki")
    ca_key, ca = _issue("saml test CA", None, None, ca=True)
    rogue_ca_key, rogue_ca = _issue("rogue CA", None, None, ca=True)
    ca_path, _ = _write(folder, "ca", ca_key, ca)
    server = _write(folder, "server", *_issue("localhost", ca_key, ca.subject, server=True))
    client = _write(folder, "client", *_issue("planner", ca_key, ca.subject))
    rogue = _write(folder, "rogue", *_issue("planner", rogue_ca_key, rogue_ca.subject))
    return Pki(ca_path, *server, *client, *rogue)


def _tls_channel(svc, pki: Pki, client: tuple[Path, Path] | None = None) -> grpc.Channel:
    creds = grpc.ssl_channel_credentials(
        root_certificates=pki.ca.read_bytes(),
        private_key=client[1].read_bytes() if client else None,
        certificate_chain=client[0].read_bytes() if client else None)
    return grpc.secure_channel(f"localhost:{svc.runtime.grpc_port}", creds, options=GRPC_OPTIONS)


def _https(svc, pki: Pki) -> httpx.Client:
    return httpx.Client(base_url=f"https://localhost:{svc.runtime.http_port}", trust_env=False, timeout=30,
                        verify=ssl.create_default_context(cafile=str(pki.ca)))


def _start_tls(checkpoint: Path, pki: Pki, **extra):
    """The servers over TLS; ``start_in_thread`` waits on plain HTTP, so readiness is polled here."""
    settings = make_settings(checkpoint, tls_cert=pki.server_cert, tls_key=pki.server_key, **extra)
    svc = start_in_thread(settings, wait_ready=False)
    with _https(svc, pki) as client:
        deadline = time.monotonic() + 60
        while client.get("/readyz").status_code != 200:
            assert time.monotonic() < deadline, "the TLS service did not get ready in 60 s"
            time.sleep(0.05)
    return svc


# ---- TLS ----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def tls_service(tiny_checkpoint, pki):
    svc = _start_tls(tiny_checkpoint, pki)
    yield svc
    stop_service(svc)


def test_https_and_grpc_over_tls_answer(tls_service, pki):
    payload = highway_request()
    with _https(tls_service, pki) as client:
        rest = client.post("/predict", json=payload)
    assert rest.status_code == 200 and "server" not in rest.headers
    with _tls_channel(tls_service, pki) as channel:
        resp = pb_grpc.MotionForecasterStub(channel).Predict(request_message(payload), timeout=30)
    assert [p.agent_id for p in resp.predictions] == ["ego"]
    assert resp.predictions[0].tail_index == pytest.approx(rest.json()["predictions"][0]["tail_index"], rel=1e-9)


def test_plain_text_to_a_tls_port_fails_cleanly_and_the_server_stays_up(tls_service, pki):
    with pytest.raises(httpx.HTTPError):
        httpx.get(f"http://127.0.0.1:{tls_service.runtime.http_port}/healthz", trust_env=False, timeout=5)
    with grpc.insecure_channel(tls_service.grpc_target, options=GRPC_OPTIONS) as channel:
        with pytest.raises(grpc.RpcError) as err:
            health_pb2_grpc.HealthStub(channel).Check(health_pb2.HealthCheckRequest(), timeout=5)
    assert err.value.code() == grpc.StatusCode.UNAVAILABLE
    with _https(tls_service, pki) as client:
        assert client.get("/healthz").status_code == 200


def test_mutual_tls_refuses_a_client_without_a_certificate_of_the_ca(tiny_checkpoint, pki):
    svc = _start_tls(tiny_checkpoint, pki, tls_client_ca=pki.ca)
    try:
        request = health_pb2.HealthCheckRequest()
        for client in (None, (pki.rogue_cert, pki.rogue_key)):
            with _tls_channel(svc, pki, client) as channel:
                with pytest.raises(grpc.RpcError) as err:
                    health_pb2_grpc.HealthStub(channel).Check(request, timeout=5)
            assert err.value.code() == grpc.StatusCode.UNAVAILABLE
        with _tls_channel(svc, pki, (pki.client_cert, pki.client_key)) as channel:
            status = health_pb2_grpc.HealthStub(channel).Check(request, timeout=5).status
        assert status == health_pb2.HealthCheckResponse.SERVING
        with _https(svc, pki) as client:  # HTTP probes carry no client certificate
            assert client.get("/readyz").status_code == 200
    finally:
        stop_service(svc)


# ---- bearer tokens ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def token_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("tokens") / "tokens"
    path.write_text(f"# planner fleet\n{TOKEN_A}\n\n{TOKEN_B}\n")
    return path


@pytest.fixture(scope="module")
def auth_service(tiny_checkpoint, token_file):
    svc = start_in_thread(make_settings(tiny_checkpoint, auth_token_file=token_file, metrics_open=False))
    yield svc
    stop_service(svc)


def _bearer(token: str | None) -> dict[str, str]:
    return {"authorization": f"Bearer {token}"} if token else {}


def _grpc_code(call) -> grpc.StatusCode:
    try:
        call()
    except grpc.RpcError as e:
        return e.code()
    return grpc.StatusCode.OK


def test_rest_needs_a_valid_token_except_on_the_probes(auth_service):
    http, payload = auth_service.http, highway_request()
    for token in (None, "wrong", TOKEN_A[:-1]):
        for method, path in (("POST", "/predict"), ("GET", "/v1/model"), ("GET", "/metrics"),
                             ("GET", "/docs"), ("GET", "/openapi.json"), ("GET", "/v1/tail-events"),
                             ("GET", "/v2/models/saml"), ("POST", "/v2/models/saml/infer")):
            r = http.request(method, path, json=payload if method == "POST" else None, headers=_bearer(token))
            assert r.status_code == 401, (token, path)
            assert r.headers["www-authenticate"] == "Bearer"
            assert set(r.json()) == {"error", "message", "detail"} and r.json()["error"] == "unauthenticated"
    assert http.post("/predict", json=payload, headers={"authorization": TOKEN_A}).status_code == 401  # no scheme
    for path in ("/healthz", "/readyz", "/v2/health/live", "/v2/health/ready", "/viz"):
        assert http.get(path).status_code == 200
    for token in (TOKEN_A, TOKEN_B):
        assert http.post("/predict", json=payload, headers=_bearer(token)).status_code == 200
        assert "saml_refused_total" in http.get("/metrics", headers=_bearer(token)).text


def test_grpc_unary_and_streams_need_a_valid_token_health_does_not(auth_service):
    with auth_service.channel() as channel:
        stub = pb_grpc.MotionForecasterStub(channel)
        message = request_message(highway_request())
        for token in (None, "wrong"):
            metadata = tuple(_bearer(token).items())
            assert _grpc_code(lambda: stub.Predict(message, metadata=metadata, timeout=10)) == \
                grpc.StatusCode.UNAUTHENTICATED
            assert _grpc_code(lambda: list(stub.StreamPredict(stream_frames(), metadata=metadata, timeout=10))) == \
                grpc.StatusCode.UNAUTHENTICATED
        good = tuple(_bearer(TOKEN_B).items())
        assert stub.Predict(message, metadata=good, timeout=30).predictions
        answers = list(stub.StreamPredict(stream_frames(), metadata=good, timeout=120))
        assert len(answers) == 50
        health = health_pb2_grpc.HealthStub(channel).Check(health_pb2.HealthCheckRequest(), timeout=10)
        assert health.status == health_pb2.HealthCheckResponse.SERVING
        v2_stub = v2_grpc.GRPCInferenceServiceStub(channel)
        assert v2_stub.ServerLive(v2.ServerLiveRequest(), timeout=10).live  # open, like the health service
        assert _grpc_code(lambda: v2_stub.ModelMetadata(v2.ModelMetadataRequest(name="saml"), timeout=10)) == \
            grpc.StatusCode.UNAUTHENTICATED
    metrics = auth_service.http.get("/metrics", headers=_bearer(TOKEN_A)).text
    assert _sample(metrics, 'saml_refused_total{reason="unauthenticated",transport="grpc"}') >= 5


def test_a_token_removed_from_the_file_is_refused_without_a_restart(auth_service, token_file):
    http, payload = auth_service.http, highway_request()
    assert http.post("/predict", json=payload, headers=_bearer(TOKEN_A)).status_code == 200
    original = token_file.read_text()
    stat = token_file.stat()
    try:
        token_file.write_text(f"{TOKEN_B}\n")
        os.utime(token_file, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1_000_000_000))
        assert http.post("/predict", json=payload, headers=_bearer(TOKEN_A)).status_code == 401
        assert http.post("/predict", json=payload, headers=_bearer(TOKEN_B)).status_code == 200
        with auth_service.channel() as channel:
            stub = pb_grpc.MotionForecasterStub(channel)
            call = lambda: stub.Predict(request_message(payload), metadata=tuple(_bearer(TOKEN_A).items()),  # noqa: E731
                                        timeout=10)
            assert _grpc_code(call) == grpc.StatusCode.UNAUTHENTICATED
    finally:
        token_file.write_text(original)
        os.utime(token_file, ns=(stat.st_atime_ns, stat.st_mtime_ns + 2_000_000_000))


def test_docs_can_be_switched_off(tiny_checkpoint):
    svc = start_in_thread(make_settings(tiny_checkpoint, docs=False))
    try:
        for path in ("/docs", "/redoc", "/openapi.json"):
            assert svc.http.get(path).status_code == 404
        assert svc.http.get("/metrics").status_code == 200
    finally:
        stop_service(svc)


# ---- rate limits --------------------------------------------------------------------------------
def _sample(metrics: str, series: str) -> float:
    line = next(line for line in metrics.splitlines() if line.startswith(series))
    return float(line.rsplit(" ", 1)[1])


def test_a_client_over_its_rate_gets_429_while_another_at_its_rate_sees_none(tiny_checkpoint, token_file):
    svc = start_in_thread(make_settings(tiny_checkpoint, auth_token_file=token_file, rate_limit=2.0, rate_burst=3))
    try:
        http = svc.http
        fast = [http.get("/v1/model", headers=_bearer(TOKEN_A)) for _ in range(10)]
        codes = [r.status_code for r in fast]
        assert codes[:3] == [200] * 3 and codes.count(429) >= 6, codes
        refused = next(r for r in fast if r.status_code == 429)
        assert int(refused.headers["retry-after"]) >= 1 and refused.json()["error"] == "rate_limited"
        slow = []
        for _ in range(4):  # 2/s: one call every 0.6 s stays within the rate
            slow.append(http.get("/v1/model", headers=_bearer(TOKEN_B)).status_code)
            time.sleep(0.6)
        assert slow == [200] * 4
        assert http.get("/healthz").status_code == 200  # probes are never limited
        with svc.channel() as channel:
            stub = pb_grpc.MotionForecasterStub(channel)
            message = request_message(highway_request())
            codes, trailers = [], []
            for _ in range(6):
                try:
                    stub.Predict(message, metadata=tuple(_bearer(TOKEN_A).items()), timeout=10)
                    codes.append(grpc.StatusCode.OK)
                except grpc.RpcError as e:
                    codes.append(e.code())
                    trailers.append(dict(e.trailing_metadata() or ()))
        assert grpc.StatusCode.RESOURCE_EXHAUSTED in codes
        assert all(int(t["retry-after"]) >= 1 for t in trailers)
        metrics = http.get("/metrics").text
        assert _sample(metrics, 'saml_refused_total{reason="rate_limited",transport="rest"}') >= 6
        assert _sample(metrics, 'saml_refused_total{reason="rate_limited",transport="grpc"}') >= 1
    finally:
        stop_service(svc)


# ---- units --------------------------------------------------------------------------------------
def test_token_bucket_refills_at_its_rate():
    now = [0.0]
    limiter = RateLimiter(rate=4.0, burst=2, clock=lambda: now[0])
    assert [limiter.acquire("a") for _ in range(2)] == [0.0, 0.0]
    assert limiter.acquire("a") == pytest.approx(0.25)
    assert limiter.acquire("b") == 0.0  # buckets are per client
    now[0] = 0.25
    assert limiter.acquire("a") == 0.0
    now[0] = 100.0  # credit never exceeds the burst
    assert [limiter.acquire("a") > 0 for _ in range(3)] == [False, False, True]


def test_token_store_names_clients_by_digest_and_refuses_empty_configuration(tmp_path, monkeypatch):
    store = TokenStore(None, f" {TOKEN_A} , {TOKEN_B}")
    assert store.client_of(TOKEN_A).startswith("token:") and TOKEN_A not in store.client_of(TOKEN_A)
    assert store.client_of(TOKEN_A) != store.client_of(TOKEN_B)
    assert store.client_of("") is None and store.client_of(TOKEN_A + "x") is None
    assert bearer_token("Bearer abc") == "abc" and bearer_token("bearer  abc ") == "abc"
    assert bearer_token("Basic abc") is None and bearer_token("Bearer") is None
    empty = tmp_path / "empty"
    empty.write_text("# nothing\n\n")
    with pytest.raises(ValueError, match="no token"):
        TokenStore(empty)
    with pytest.raises(ValueError, match="missing"):
        TokenStore(tmp_path / "missing")
    monkeypatch.delenv("SAML_AUTH_TOKENS", raising=False)
    assert TokenStore.from_settings(None) is None

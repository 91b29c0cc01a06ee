"""The Kubernetes and KServe manifests, rendered as ``kubectl apply -k`` would (tools/render_k8s),
validated offline (``kubernetes-validate`` for Kubernetes' kinds, deploy/k8s/schemas for the
custom ones) and read for what a reviewer checks: probes, limits, no root, no ``latest``."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))
from render_k8s import RenderError, merge, render  # noqa: E402

kv = pytest.importorskip("kubernetes_validate")
jsonschema = pytest.importorskip("jsonschema")

K8S_VERSION = "1.33"
OVERLAYS = ("dev", "prod")
CUSTOM_SCHEMAS = {
    ("monitoring.coreos.com/v1", "ServiceMonitor"): "servicemonitor-monitoring-v1.json",
    ("serving.kserve.io/v1beta1", "InferenceService"): "inferenceservice-serving-v1beta1.json",
}
GRACE_PERIOD_S = 10  # SAML_GRACE_PERIOD_S in the Deployment


def _by_kind(docs):
    return {d["kind"]: d for d in docs}


def _validate(doc) -> None:
    custom = CUSTOM_SCHEMAS.get((doc["apiVersion"], doc["kind"]))
    if custom is None:
        kv.validate(doc, K8S_VERSION, strict=True)
        return
    schema = json.loads((REPO / "deploy/k8s/schemas" / custom).read_text())
    jsonschema.validate(doc, schema)
    if doc["kind"] == "InferenceService":  # its container is a core Container: check it as one
        predictor = doc["spec"]["predictor"]
        pod = {"apiVersion": "v1", "kind": "Pod", "metadata": {"name": "predictor"},
               "spec": {"containers": predictor["containers"], "volumes": predictor.get("volumes", [])}}
        kv.validate(pod, K8S_VERSION, strict=True)


def _env(container) -> dict[str, str]:
    return {e["name"]: e.get("value") for e in container.get("env", [])}


def _check_container(c, where: str) -> None:
    image = c["image"]
    assert ":" in image and not image.endswith(":latest"), f"{where}: image {image!r} needs a pinned tag"
    res = c["resources"]
    for kind in ("requests", "limits"):
        assert {"cpu", "memory"} <= set(res[kind]), f"{where}: {kind} need cpu and memory"
    assert res["limits"]["cpu"] == res["requests"]["cpu"] == "1", f"{where}: one CPU per replica"
    sc = c["securityContext"]
    assert sc["allowPrivilegeEscalation"] is False and sc["readOnlyRootFilesystem"] is True, where
    assert sc["capabilities"]["drop"] == ["ALL"], where
    assert c["readinessProbe"]["httpGet"]["path"] == "/readyz", where
    assert c["livenessProbe"]["httpGet"]["path"] == "/healthz", where
    assert any(m["mountPath"] == "/tmp" for m in c["volumeMounts"]), f"{where}: a writable /tmp"


@pytest.mark.parametrize("overlay", OVERLAYS)
def test_overlays_render_and_validate(overlay):
    docs = render(REPO / "deploy/k8s/overlays" / overlay)
    kinds = sorted(d["kind"] for d in docs)
    assert kinds == sorted(["Deployment", "Service", "HorizontalPodAutoscaler", "PodDisruptionBudget",
                            "NetworkPolicy", "ServiceMonitor", "ConfigMap"])
    for doc in docs:
        _validate(doc)
        assert doc["metadata"]["namespace"] == ("saml-dev" if overlay == "dev" else "saml")
        assert doc["metadata"]["labels"]["app.kubernetes.io/name"] == "saml"


@pytest.mark.parametrize("overlay", OVERLAYS)
def test_what_a_reviewer_checks(overlay):
    k = _by_kind(render(REPO / "deploy/k8s/overlays" / overlay))
    dep, svc, hpa, pdb, netpol, mon = (k[n] for n in ("Deployment", "Service", "HorizontalPodAutoscaler",
                                                      "PodDisruptionBudget", "NetworkPolicy", "ServiceMonitor"))
    pod_labels = dep["spec"]["template"]["metadata"]["labels"]
    pod = dep["spec"]["template"]["spec"]
    (c,) = pod["containers"]
    _check_container(c, f"{overlay} Deployment")
    assert pod["securityContext"]["runAsNonRoot"] is True and pod["securityContext"]["runAsUser"] != 0
    assert pod["automountServiceAccountToken"] is False
    # graceful termination: the preStop pause and the drain fit in the grace period
    assert _env(c)["SAML_GRACE_PERIOD_S"] == str(GRACE_PERIOD_S)
    assert pod["terminationGracePeriodSeconds"] > c["lifecycle"]["preStop"]["sleep"]["seconds"] + GRACE_PERIOD_S
    # selectors all find the pods; ports line up
    for selector in (dep["spec"]["selector"]["matchLabels"], svc["spec"]["selector"],
                     pdb["spec"]["selector"]["matchLabels"], netpol["spec"]["podSelector"]["matchLabels"]):
        assert selector.items() <= pod_labels.items()
    ports = {p["name"]: p["containerPort"] for p in c["ports"]}
    assert ports == {"http": 8000, "grpc": 50051}
    assert {p["targetPort"] for p in svc["spec"]["ports"]} == set(ports)
    allowed = {p["port"] for rule in netpol["spec"]["ingress"] for p in rule["ports"]}
    assert allowed == set(ports.values()) and netpol["spec"]["egress"] == []
    assert mon["spec"]["selector"]["matchLabels"].items() <= svc["metadata"]["labels"].items()
    assert {e["port"] for e in mon["spec"]["endpoints"]} <= {p["name"] for p in svc["spec"]["ports"]}
    # autoscaling on CPU and on the in-flight metric the adapter rule serves
    assert hpa["spec"]["scaleTargetRef"] == {"apiVersion": "apps/v1", "kind": "Deployment", "name": dep["metadata"]["name"]}
    metrics = {m["type"]: m for m in hpa["spec"]["metrics"]}
    assert metrics["Resource"]["resource"]["name"] == "cpu"
    served = metrics["Pods"]["pods"]["metric"]["name"]
    assert f'as: "{served}"' in k["ConfigMap"]["data"]["config.yaml"]
    assert hpa["spec"]["minReplicas"] >= pdb["spec"]["minAvailable"] + (1 if overlay == "prod" else 0)
    assert dep["spec"]["replicas"] == (1 if overlay == "dev" else 3)


def test_prod_serves_tls_tokens_and_limits_and_probes_over_https():
    dep = _by_kind(render(REPO / "deploy/k8s/overlays/prod"))["Deployment"]
    (c,) = dep["spec"]["template"]["spec"]["containers"]
    env = _env(c)
    mounts = {m["mountPath"] for m in c["volumeMounts"]}
    for var in ("SAML_TLS_CERT", "SAML_TLS_KEY", "SAML_TLS_CLIENT_CA", "SAML_AUTH_TOKEN_FILE"):
        assert str(Path(env[var]).parent) in mounts, var
    assert float(env["SAML_RATE_LIMIT"]) > 0 and env["SAML_DOCS"] == "false"
    for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
        assert c[probe]["httpGet"]["scheme"] == "HTTPS" and "grpc" not in c[probe]
    secrets = {v["secret"]["secretName"] for v in dep["spec"]["template"]["spec"]["volumes"] if "secret" in v}
    assert secrets == {"saml-tls", "saml-tokens"}


def test_dev_uses_the_native_grpc_health_probe_on_the_forecaster():
    dep = _by_kind(render(REPO / "deploy/k8s/overlays/dev"))["Deployment"]
    (c,) = dep["spec"]["template"]["spec"]["containers"]
    assert c["startupProbe"]["grpc"] == {"port": 50051, "service": "saml.v1.MotionForecaster"}


def test_kserve_inference_service_validates_and_serves_the_same_image():
    (isvc,) = render(REPO / "deploy/kserve")
    _validate(isvc)
    (c,) = isvc["spec"]["predictor"]["containers"]
    _check_container(c, "InferenceService")
    dep = _by_kind(render(REPO / "deploy/k8s/base"))["Deployment"]
    assert c["image"] == dep["spec"]["template"]["spec"]["containers"][0]["image"]
    assert c["securityContext"]["runAsNonRoot"] is True
    port = c["ports"][0]["containerPort"]
    assert c["readinessProbe"]["httpGet"]["port"] == port and "--http-port" in c["args"]
    assert c["args"][c["args"].index("--http-port") + 1] == str(port)


def test_a_misspelt_field_fails_validation():
    dep = _by_kind(render(REPO / "deploy/k8s/base"))["Deployment"]
    dep["spec"]["template"]["spec"]["containers"][0]["resource"] = {}  # not "resources"
    with pytest.raises(kv.ValidationError):
        kv.validate(dep, K8S_VERSION, strict=True)
    mon = _by_kind(render(REPO / "deploy/k8s/base"))["ServiceMonitor"]
    mon["spec"]["endpoints"][0]["intervall"] = "15s"
    with pytest.raises(jsonschema.ValidationError):
        _validate(mon)


def test_renderer_merges_like_kustomize_and_refuses_what_it_does_not_implement(tmp_path):
    base = {"env": [{"name": "A", "value": "1"}, {"name": "B", "value": "2"}], "probe": {"grpc": {"port": 1}, "period": 2},
            "args": ["x", "y"]}
    patch = {"env": [{"name": "B", "value": "3"}, {"name": "C", "value": "4"}], "probe": {"grpc": None, "httpGet": {}},
             "args": ["z"]}
    assert merge(base, patch) == {"env": [{"name": "A", "value": "1"}, {"name": "B", "value": "3"},
                                          {"name": "C", "value": "4"}],
                                  "probe": {"period": 2, "httpGet": {}}, "args": ["z"]}
    (tmp_path / "kustomization.yaml").write_text("resources: []\nconfigMapGenerator: []\n")
    with pytest.raises(RenderError, match=re.escape("configMapGenerator")):
        render(tmp_path)

"""deploy/ and docker-compose.yml: they parse, reference files that exist, every dashboard panel
uses the provisioned datasource uid, and every metric a panel or alert queries is exported by
the running service."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

yaml = pytest.importorskip("yaml", reason="PyYAML (dev dependency) parses the deploy files")

REPO = Path(__file__).resolve().parents[2]
DEPLOY = REPO / "deploy"
DASHBOARD = DEPLOY / "grafana" / "dashboards" / "saml-service.json"
PROMQL_BUILTINS = {"up"}


def load_yaml(path: Path):
    return yaml.safe_load(path.read_text())


def datasource_uids() -> set[str]:
    prov = load_yaml(DEPLOY / "grafana" / "provisioning" / "datasources" / "prometheus.yml")
    return {ds["uid"] for ds in prov["datasources"]}


def dashboard_exprs() -> list[str]:
    return [t["expr"] for p in json.loads(DASHBOARD.read_text())["panels"] for t in p["targets"]]


def alert_rules() -> list[dict]:
    return [r for g in load_yaml(DEPLOY / "prometheus" / "alerts.yml")["groups"] for r in g["rules"]]


def metric_names(expr: str) -> set[str]:
    """Series names in a PromQL expression (``saml_*`` and the built-ins it uses)."""
    names = set(re.findall(r"\bsaml_[a-zA-Z0-9_]+", expr))
    return names | {w for w in re.findall(r"\b([a-z_]+)\{", expr) if w in PROMQL_BUILTINS}


def exported_series(exposition: str) -> set[str]:
    """Every series name the exposition can carry, from its ``# TYPE`` lines."""
    out = set()
    for line in exposition.splitlines():
        if not line.startswith("# TYPE "):
            continue
        _, _, name, kind = line.split()
        if kind == "histogram":
            out |= {f"{name}_bucket", f"{name}_count", f"{name}_sum"}
        elif kind == "summary":
            out |= {f"{name}_count", f"{name}_sum", name}
        else:
            out.add(name)
    return out


def test_compose_file_wires_service_prometheus_and_grafana():
    compose = load_yaml(REPO / "docker-compose.yml")
    services = compose["services"]
    assert set(services) == {"saml", "prometheus", "grafana"}
    assert {"127.0.0.1:8000:8000", "127.0.0.1:50051:50051"} <= {default_port(p) for p in services["saml"]["ports"]}
    for name in ("prometheus", "grafana"):
        for volume in services[name]["volumes"]:
            host = volume.split(":")[0]
            assert (REPO / host).exists(), f"{name} mounts {host}, which is not in the repo"
    prom = load_yaml(DEPLOY / "prometheus" / "prometheus.yml")
    [job] = prom["scrape_configs"]
    assert job["static_configs"][0]["targets"] == ["saml:8000"] and job["metrics_path"] == "/metrics"
    assert prom["rule_files"] == ["/etc/prometheus/alerts.yml"]


def default_port(mapping: str) -> str:
    """A compose port mapping with ``${VAR:-default}`` replaced by its default (no environment)."""
    return re.sub(r"\$\{[A-Z_]+:-([^}]*)\}", r"\1", mapping)


def test_compose_publishes_on_loopback_and_grafana_needs_a_password():
    """Issue 11: every published port binds 127.0.0.1 unless SAML_BIND_ADDRESS says otherwise;
    Grafana has no anonymous viewer and its admin password comes from the environment (compose
    refuses to start without it, so Grafana's default admin/admin is never live)."""
    services = load_yaml(REPO / "docker-compose.yml")["services"]
    ports = [default_port(p) for svc in services.values() for p in svc.get("ports", [])]
    assert len(ports) == 4 and all(p.startswith("127.0.0.1:") for p in ports), ports
    env = services["grafana"]["environment"]
    assert env["GF_AUTH_ANONYMOUS_ENABLED"] == "false" and "GF_AUTH_ANONYMOUS_ORG_ROLE" not in env
    assert re.fullmatch(r"\$\{GRAFANA_ADMIN_PASSWORD:\?.+\}", env["GF_SECURITY_ADMIN_PASSWORD"])


def test_dockerfile_is_complete():
    text = (REPO / "Dockerfile").read_text()
    assert "FROM python:3.11-slim" in text
    assert "pip install torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu" in text
    runs = [line for line in text.splitlines() if line.startswith("RUN ")]
    assert runs[0].startswith("RUN pip install torch==2.13.0")
    # then the serving dependencies at their locked versions and hashes, then the project alone
    assert runs[1] == "RUN pip install --require-hashes --no-deps -r requirements/serve.lock"
    assert any("pip install --no-deps '.[serve]' && pip check" in r for r in runs[2:])
    assert re.search(r"^USER saml$", text, re.M) and "HEALTHCHECK" in text and "/readyz" in text
    assert re.search(r"^EXPOSE 8000 50051$", text, re.M)


def test_every_panel_uses_the_provisioned_datasource_uid():
    uids = datasource_uids()
    assert uids == {"saml-prometheus"}
    dashboard = json.loads(DASHBOARD.read_text())
    assert "${" not in DASHBOARD.read_text()
    assert dashboard["uid"] == "saml-service"
    for panel in dashboard["panels"]:
        assert panel["datasource"]["uid"] in uids, panel["title"]
        assert panel["targets"], panel["title"]
        for target in panel["targets"]:
            assert target["datasource"]["uid"] in uids, panel["title"]
    ids = [p["id"] for p in dashboard["panels"]]
    assert len(ids) == len(set(ids))
    provider = load_yaml(DEPLOY / "grafana" / "provisioning" / "dashboards" / "saml.yml")
    assert provider["providers"][0]["options"]["path"] == "/var/lib/grafana/dashboards"


def test_dashboard_has_the_required_panels():
    panels = {p["title"]: p for p in json.loads(DASHBOARD.read_text())["panels"]}
    text = json.dumps(panels)
    assert any(p["type"] == "heatmap" and "saml_tail_index_bucket" in json.dumps(p) for p in panels.values())
    for needle in ("histogram_quantile(0.5,", "histogram_quantile(0.95,", "histogram_quantile(0.99,",
                   "saml_errors_total", "saml_tail_events_total", "saml_active_streams",
                   "saml_latency_budget_miss_total", "by (transport"):
        assert needle in text, needle


def test_alert_rules_cover_budget_misses_and_tail_spikes():
    rules = {r["alert"]: r for r in alert_rules()}
    assert {"SamlLatencyBudgetMisses", "SamlTailEventSpike", "SamlServerErrors", "SamlNotReady"} <= set(rules)
    assert "saml_latency_budget_miss_total" in rules["SamlLatencyBudgetMisses"]["expr"]
    assert "0.021" in rules["SamlP99LatencyOverBudget"]["expr"]
    for rule in rules.values():
        assert rule["labels"]["severity"] in {"info", "warning", "critical"}
        assert rule["annotations"]["summary"]


def test_every_queried_metric_is_exported_by_the_service(service):
    exported = exported_series(service.metrics_text()) | PROMQL_BUILTINS
    queried = set().union(*(metric_names(e) for e in dashboard_exprs() + [r["expr"] for r in alert_rules()]))
    assert {"saml_request_duration_seconds_bucket", "saml_tail_events_total", "up"} <= queried
    missing = queried - exported
    assert not missing, f"queried but not exported: {sorted(missing)}"

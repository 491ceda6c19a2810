"""The Kubernetes manifests of ``deploy/k8s/`` (docs/deploy.md, "A cluster for 5,000"): each
document well-formed, the probes on ``/readyz`` and ``/healthz``, cookie affinity and long
websocket timeouts on the Ingress, the pieces naming each other, and every setting they set
one the app knows and accepts. (The cluster itself is on paper: nothing here applies them.)"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml
from fastapi.testclient import TestClient

from lagrangelab.app import create_app
from lagrangelab.settings import Settings, settings_table

K8S = Path(__file__).resolve().parents[1] / "deploy" / "k8s"


def _documents() -> dict[str, dict]:
    docs = {}
    for path in sorted(K8S.glob("*.yaml")):
        for doc in yaml.safe_load_all(path.read_text()):
            if doc is not None:
                docs[f"{doc.get('kind')}/{path.name}"] = doc
    return docs


DOCS = _documents()


def _one(kind: str) -> dict:
    (doc,) = [d for d in DOCS.values() if d["kind"] == kind]
    return doc


@pytest.mark.parametrize("name", sorted(DOCS))
def test_every_manifest_is_well_formed(name):
    doc = DOCS[name]
    api = doc.get("apiVersion")
    assert api == "v1" or re.fullmatch(r"[a-z0-9.-]+/v\d+((alpha|beta)\d+)?", str(api)), doc
    assert isinstance(doc.get("kind"), str) and doc["kind"][0].isupper(), doc
    if doc["kind"] != "Kustomization":
        assert doc["metadata"]["name"] == "lagrangelab", doc["metadata"]
        if doc["kind"] != "Namespace":
            assert doc["metadata"]["namespace"] == "lagrangelab", doc["metadata"]


def test_the_kustomization_lists_every_manifest():
    listed = _one("Kustomization")["resources"]
    files = sorted(p.name for p in K8S.glob("*.yaml") if p.name != "kustomization.yaml")
    assert sorted(listed) == files


def _container() -> dict:
    (container,) = _one("Deployment")["spec"]["template"]["spec"]["containers"]
    return container


def test_the_workers_are_probed_on_readyz_and_healthz():
    c = _container()
    port = {p["name"]: p["containerPort"] for p in c["ports"]}["http"]
    assert c["readinessProbe"]["httpGet"] == {"path": "/readyz", "port": "http"}
    assert c["livenessProbe"]["httpGet"] == {"path": "/healthz", "port": "http"}
    assert c["startupProbe"]["httpGet"]["path"] == "/healthz"
    settings = _settings()
    assert settings.port == port and settings.host == "0.0.0.0"
    with TestClient(create_app(Settings(database_url="sqlite://", viewer=False))) as client:
        for path in ("/readyz", "/healthz", "/metrics"):  # the app serves what is probed
            assert client.get(path).status_code == 200, path
    template = _one("Deployment")["spec"]["template"]
    assert template["metadata"]["annotations"]["prometheus.io/path"] == "/metrics"
    assert template["metadata"]["annotations"]["prometheus.io/port"] == str(port)


def test_the_ingress_keeps_a_browser_on_its_pod_and_its_websockets_open():
    ingress = _one("Ingress")
    notes = ingress["metadata"]["annotations"]
    assert notes["nginx.ingress.kubernetes.io/affinity"] == "cookie"
    assert notes["nginx.ingress.kubernetes.io/affinity-mode"] == "persistent"
    assert notes["nginx.ingress.kubernetes.io/session-cookie-name"]
    for timeout in ("proxy-read-timeout", "proxy-send-timeout"):
        assert int(notes[f"nginx.ingress.kubernetes.io/{timeout}"]) >= 3600
    assert ingress["spec"]["ingressClassName"] == "nginx"
    (rule,) = ingress["spec"]["rules"]
    (path,) = rule["http"]["paths"]
    service = _one("Service")
    assert path["backend"]["service"]["name"] == service["metadata"]["name"]
    assert path["backend"]["service"]["port"]["name"] in {
        p["name"] for p in service["spec"]["ports"]
    }
    assert rule["host"] in _settings().public_origins[0]


def test_the_service_selects_the_workers():
    pods = _one("Deployment")["spec"]["template"]["metadata"]["labels"]
    selector = _one("Service")["spec"]["selector"]
    assert selector.items() <= pods.items()
    assert _one("Deployment")["spec"]["selector"]["matchLabels"].items() <= pods.items()
    assert _one("PodDisruptionBudget")["spec"]["selector"]["matchLabels"].items() <= pods.items()


def _settings() -> Settings:
    """The settings a worker pod gets from the ConfigMap and the Secret."""
    config, secret = _one("ConfigMap")["data"], _one("Secret")["stringData"]
    refs = {(k, ref["name"]) for e in _container()["envFrom"] for k, ref in e.items()}
    names = {_one(kind)["metadata"]["name"] for kind in ("ConfigMap", "Secret")}
    assert (
        refs
        == {("configMapRef", "lagrangelab"), ("secretRef", "lagrangelab")}
        == {(k, n) for k in ("configMapRef", "secretRef") for n in names}
    )
    return Settings.from_env({**config, **secret}, warm_default=True)


def test_every_variable_set_is_a_setting_the_app_accepts():
    known = {row.split("`")[1] for row in settings_table().splitlines()[2:]}
    env = {**_one("ConfigMap")["data"], **_one("Secret")["stringData"]}
    unknown = {k for k in env if k not in known and k != "LAGRANGELAB_CACHE"}
    assert not unknown  # a typo would be ignored silently by the app
    settings = _settings()
    assert settings.database is not None and settings.database.startswith("postgresql://")
    assert settings.log_format == "json" and settings.warm

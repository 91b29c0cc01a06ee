"""Render a Kustomize folder of ``deploy/k8s`` without ``kustomize`` (none on this machine), so
``make test`` can validate what ``kubectl apply -k`` would apply.

It implements the subset the project's kustomizations use, with kustomize's semantics:
``resources`` (files and folders with their own kustomization), ``namespace``, ``labels``
(``pairs`` on every object's metadata), ``images`` (``newName``/``newTag`` of matching container
images), ``replicas`` and ``patches`` (strategic-merge patches from files: maps merge, a ``null``
deletes the key, lists of maps with a ``name`` merge by name, other lists are replaced). Anything
else in a kustomization is refused rather than ignored::

    python tools/render_k8s.py deploy/k8s/overlays/prod > prod.yaml
"""

from __future__ import annotations

import copy
import sys
from pathlib import Path
from typing import Any

import yaml

SUPPORTED = {"apiVersion", "kind", "resources", "namespace", "labels", "images", "replicas", "patches"}
CLUSTER_SCOPED = {"Namespace", "ClusterRole", "ClusterRoleBinding", "CustomResourceDefinition"}


class RenderError(ValueError):
    """A kustomization this renderer cannot render faithfully."""


def merge(base: Any, patch: Any) -> Any:
    """Strategic merge of ``patch`` onto ``base`` (see the module docstring)."""
    if isinstance(base, dict) and isinstance(patch, dict):
        out = dict(base)
        for key, value in patch.items():
            if value is None:
                out.pop(key, None)
            elif key in out:
                out[key] = merge(out[key], value)
            else:
                out[key] = copy.deepcopy(value)
        return out
    if (isinstance(base, list) and isinstance(patch, list) and base and patch
            and all(isinstance(x, dict) and "name" in x for x in base + patch)):
        out = [dict(x) for x in base]
        for item in patch:
            at = next((i for i, x in enumerate(out) if x["name"] == item["name"]), None)
            if at is None:
                out.append(copy.deepcopy(item))
            else:
                out[at] = merge(out[at], item)
        return out
    return copy.deepcopy(patch)


def _key(doc: dict[str, Any]) -> tuple[str, str]:
    return doc["kind"], doc["metadata"]["name"]


def _containers(doc: dict[str, Any]) -> list[dict[str, Any]]:
    spec = doc.get("spec", {})
    pod = spec.get("template", {}).get("spec", {})
    found = pod.get("containers", []) + pod.get("initContainers", [])
    predictor = spec.get("predictor", {})  # KServe InferenceService
    return found + predictor.get("containers", [])


def _set_image(doc: dict[str, Any], image: dict[str, Any]) -> None:
    for container in _containers(doc):
        name, _, tag = container["image"].partition(":")
        if name == image["name"]:
            new_name = image.get("newName", name)
            new_tag = image.get("newTag", tag)
            container["image"] = f"{new_name}:{new_tag}" if new_tag else new_name


def load_docs(path: Path) -> list[dict[str, Any]]:
    return [d for d in yaml.safe_load_all(path.read_text()) if d]


def render(folder: str | Path) -> list[dict[str, Any]]:
    """The objects ``kustomize build folder`` would print (in resource order)."""
    folder = Path(folder)
    kfile = folder / "kustomization.yaml"
    if not kfile.is_file():
        raise RenderError(f"{folder}: no kustomization.yaml")
    k = yaml.safe_load(kfile.read_text())
    unknown = set(k) - SUPPORTED
    if unknown:
        raise RenderError(f"{kfile}: fields this renderer does not implement: {sorted(unknown)}")
    docs: list[dict[str, Any]] = []
    for res in k.get("resources", []):
        target = folder / res
        docs += render(target) if target.is_dir() else load_docs(target)
    for patch_ref in k.get("patches", []):
        for patch in load_docs(folder / patch_ref["path"]):
            at = next((i for i, d in enumerate(docs) if _key(d) == _key(patch)), None)
            if at is None:
                raise RenderError(f"{patch_ref['path']}: no {_key(patch)} to patch")
            docs[at] = merge(docs[at], patch)
    for rep in k.get("replicas", []):
        for doc in docs:
            if doc["metadata"]["name"] == rep["name"] and doc["kind"] in ("Deployment", "StatefulSet"):
                doc["spec"]["replicas"] = rep["count"]
    for image in k.get("images", []):
        for doc in docs:
            _set_image(doc, image)
    for group in k.get("labels", []):
        if group.get("includeSelectors") or group.get("includeTemplates"):
            raise RenderError(f"{kfile}: labels with includeSelectors/includeTemplates are not implemented")
        for doc in docs:
            doc["metadata"].setdefault("labels", {}).update(group["pairs"])
    if "namespace" in k:
        for doc in docs:
            if doc["kind"] not in CLUSTER_SCOPED:
                doc["metadata"]["namespace"] = k["namespace"]
    return docs


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: python tools/render_k8s.py KUSTOMIZATION_FOLDER", file=sys.stderr)
        return 2
    yaml.safe_dump_all(render(argv[0]), sys.stdout, sort_keys=False)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

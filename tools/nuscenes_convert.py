"""Convert the nuScenes prediction challenge into the intermediate read by ``model.data.nuscenes``.

``nuscenes-devkit`` 1.2.0 needs ``numpy<2``, so it cannot live in the project's environment. This
script runs in an isolated one and imports nothing from the project (only the standard library
and the devkit)::

    python3 -m venv .venv-nuscenes
    .venv-nuscenes/bin/pip install nuscenes-devkit==1.2.0
    .venv-nuscenes/bin/python tools/nuscenes_convert.py \\
        --dataroot /data/sets/nuscenes --version v1.0-trainval --out data/nuscenes-saml
    # v1.0-mini: --version v1.0-mini (splits mini_train, mini_val)

then, in the project's environment: ``saml train --data nuscenes:data/nuscenes-saml ...`` or
``model.data.convert.convert("nuscenes", "data/nuscenes-saml", profile, out)``.

Splits come from ``nuscenes.eval.prediction.splits.get_prediction_challenge_split``
(``train``, ``train_val``, ``val`` for v1.0-trainval; ``mini_train``, ``mini_val`` for v1.0-mini);
map lanes from ``NuScenesMap.get_records_in_radius`` and ``discretize_lanes``.

Output (format ``saml-nuscenes/1``)::

    OUT/meta.json            format, version, options, per-split line and target counts
    OUT/<split>.jsonl.gz     one JSON object per line, one line per challenge sample token

Each line::

    {"sample_token": str, "scene": "scene-0103", "map": "boston-seaport",
     "t_now": seconds since the scene's first sample,
     "targets": [instance tokens of the challenge items at this sample],
     "agents": [{"id": instance token, "category": "vehicle.car", "type": "vehicle",
                 "length": m, "width": m, "t": [s], "x": [m], "y": [m], "heading": [rad]}],
     "lanes": [{"id": lane or lane-connector token, "points": [[x, y], ...]}]}

Every agent annotated at the sample is listed with up to ``--history-s`` of past keyframes and the
current one; targets also carry up to ``--future-s`` of future keyframes (neighbours' futures are
not needed by a forecaster and are left out to keep the files small). Positions are the box
centres in the global frame (metres), heading the box yaw (``rotation`` quaternion, radians CCW
from +x). Lanes are those within ``--lane-radius`` of any target, discretized every
``--lane-resolution`` metres.
"""

from __future__ import annotations

import argparse
import gzip
import json
import math
import sys
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

FORMAT = "saml-nuscenes/1"
SPLITS_BY_VERSION = {
    "v1.0-trainval": ("train", "train_val", "val"),
    "v1.0-mini": ("mini_train", "mini_val"),
}
Getter = Callable[[str, str], dict]  # NuScenes.get(table, token)
LanesNear = Callable[[str, list[tuple[float, float]]], list[dict]]


def quaternion_yaw(q: Iterable[float]) -> float:
    """Yaw (rotation about +z, radians in (-pi, pi]) of a ``[w, x, y, z]`` quaternion."""
    w, x, y, z = (float(v) for v in q)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def category_type(category: str) -> str:
    """nuScenes category -> agent type (vehicle, pedestrian, cyclist, unknown).

    Bicycles are cyclists; motorcycles ride in lanes at vehicle speed and are vehicles (as in the
    project's CommonRoad and AV2 readers).
    """
    if category.startswith("human.pedestrian"):
        return "pedestrian"
    if category == "vehicle.bicycle":
        return "cyclist"
    if category.startswith("vehicle."):
        return "vehicle"
    return "unknown"


def challenge_targets(tokens: Iterable[str]) -> dict[str, list[str]]:
    """``["<instance>_<sample>", ...]`` -> ``{sample: [instance, ...]}`` in first-seen order."""
    out: dict[str, list[str]] = {}
    for tok in tokens:
        instance, sep, sample = tok.partition("_")
        if not sep or not instance or not sample:
            raise ValueError(f"challenge token {tok!r} is not <instance_token>_<sample_token>")
        out.setdefault(sample, []).append(instance)
    return out


def walk(get: Getter, annotation: dict, direction: str, max_seconds: float) -> list[dict]:
    """Annotations of the same instance following ``prev`` or ``next`` links, at most
    ``max_seconds`` away from ``annotation`` (which is not included), nearest first."""
    if direction not in ("prev", "next"):
        raise ValueError(f"direction must be 'prev' or 'next', got {direction!r}")
    t0 = get("sample", annotation["sample_token"])["timestamp"]
    out: list[dict] = []
    token = annotation[direction]
    while token:
        ann = get("sample_annotation", token)
        if abs(get("sample", ann["sample_token"])["timestamp"] - t0) > max_seconds * 1e6 + 1e3:
            break
        out.append(ann)
        token = ann[direction]
    return out


def agent_record(get: Getter, annotations: list[dict], t0_us: int) -> dict[str, Any]:
    """Time-ordered annotations of one instance -> an agent entry of the intermediate."""
    first = annotations[0]
    width, length = float(first["size"][0]), float(first["size"][1])  # size is [w, l, h]
    t = [(get("sample", a["sample_token"])["timestamp"] - t0_us) / 1e6 for a in annotations]
    return {
        "id": first["instance_token"],
        "category": first["category_name"],
        "type": category_type(first["category_name"]),
        "length": round(length, 3), "width": round(width, 3),
        "t": [round(v, 6) for v in t],
        "x": [round(float(a["translation"][0]), 3) for a in annotations],
        "y": [round(float(a["translation"][1]), 3) for a in annotations],
        "heading": [round(quaternion_yaw(a["rotation"]), 5) for a in annotations],
    }


def sample_record(get: Getter, sample_token: str, targets: list[str], history_s: float,
                  future_s: float, lanes_near: LanesNear) -> dict[str, Any]:
    """One line of the intermediate: every agent at ``sample_token``, its lanes and targets.

    ``lanes_near(map_name, points)`` returns ``[{"id", "points"}]`` lanes near the points.
    """
    sample = get("sample", sample_token)
    scene = get("scene", sample["scene_token"])
    t0_us = get("sample", scene["first_sample_token"])["timestamp"]
    map_name = get("log", scene["log_token"])["location"]
    agents, current = [], {}
    for ann_token in sample["anns"]:
        ann = get("sample_annotation", ann_token)
        x, y = float(ann["translation"][0]), float(ann["translation"][1])
        current[ann["instance_token"]] = (x, y)
        past = walk(get, ann, "prev", history_s)[::-1]
        future = walk(get, ann, "next", future_s) if ann["instance_token"] in targets else []
        agents.append(agent_record(get, past + [ann] + future, t0_us))
    missing = [t for t in targets if t not in current]
    if missing:
        raise ValueError(f"sample {sample_token}: challenge instance(s) {missing} not annotated")
    return {
        "sample_token": sample_token,
        "scene": scene["name"],
        "map": map_name,
        "t_now": round((sample["timestamp"] - t0_us) / 1e6, 6),
        "targets": list(targets),
        "agents": agents,
        "lanes": lanes_near(map_name, [current[t] for t in targets]),
    }


def write_jsonl(records: Iterable[dict], path: Path) -> int:
    """Write records as gzip-compressed JSON lines (deterministic: no mtime); returns the count."""
    n = 0
    with open(path, "wb") as raw, gzip.GzipFile(fileobj=raw, mode="wb", mtime=0) as gz:
        for rec in records:
            gz.write((json.dumps(rec, separators=(",", ":"), sort_keys=True) + "\n").encode())
            n += 1
    return n


def map_lanes_near(maps: dict[str, Any], radius: float, resolution: float) -> LanesNear:
    """``lanes_near`` over ``NuScenesMap`` objects: lanes and lane connectors within ``radius``
    of any point, discretized every ``resolution`` metres."""
    def lanes_near(map_name: str, points: list[tuple[float, float]]) -> list[dict]:
        nmap = maps[map_name]
        tokens: list[str] = []
        for x, y in points:
            rec = nmap.get_records_in_radius(x, y, radius, ["lane", "lane_connector"])
            tokens += [t for t in rec["lane"] + rec["lane_connector"] if t not in tokens]
        poses = nmap.discretize_lanes(tokens, resolution)
        return [{"id": tok, "points": [[round(p[0], 3), round(p[1], 3)] for p in poses[tok]]}
                for tok in tokens if len(poses.get(tok, [])) > 0]
    return lanes_near


def convert(dataroot: str, version: str, out: Path, history_s: float, future_s: float,
            lane_radius: float, lane_resolution: float, splits: Iterable[str] | None = None,
            limit: int = 0) -> dict[str, Any]:
    """Run the devkit and write the intermediate (see the module docstring)."""
    from nuscenes import NuScenes
    from nuscenes.eval.prediction.splits import get_prediction_challenge_split
    from nuscenes.map_expansion.map_api import NuScenesMap

    nusc = NuScenes(version=version, dataroot=dataroot, verbose=False)
    maps = {log["location"]: None for log in nusc.log}
    for name in maps:
        maps[name] = NuScenesMap(dataroot=dataroot, map_name=name)
    lanes_near = map_lanes_near(maps, lane_radius, lane_resolution)
    out.mkdir(parents=True, exist_ok=True)
    counts: dict[str, dict[str, int]] = {}
    for split in splits or SPLITS_BY_VERSION[version]:
        by_sample = challenge_targets(get_prediction_challenge_split(split, dataroot=dataroot))
        items = list(by_sample.items())[: limit or None]

        def records() -> Iterator[dict]:
            for i, (sample_token, targets) in enumerate(items):
                if i % 500 == 0:
                    print(f"{split}: {i}/{len(items)} samples", file=sys.stderr)
                yield sample_record(nusc.get, sample_token, targets, history_s, future_s,
                                    lanes_near)

        lines = write_jsonl(records(), out / f"{split}.jsonl.gz")
        counts[split] = {"lines": lines, "targets": sum(len(t) for _, t in items)}
    meta = {"format": FORMAT, "version": version, "history_s": history_s, "future_s": future_s,
            "lane_radius_m": lane_radius, "lane_resolution_m": lane_resolution, "splits": counts}
    (out / "meta.json").write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n")
    return meta


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--dataroot", required=True, help="nuScenes root (samples/, maps/, v1.0-*/)")
    p.add_argument("--version", default="v1.0-trainval", choices=sorted(SPLITS_BY_VERSION))
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--splits", nargs="*", default=None, help="default: all of the version's")
    p.add_argument("--history-s", type=float, default=2.0, help="challenge rule: at most 2 s")
    p.add_argument("--future-s", type=float, default=6.0)
    p.add_argument("--lane-radius", type=float, default=60.0)
    p.add_argument("--lane-resolution", type=float, default=1.0)
    p.add_argument("--limit", type=int, default=0, help="samples per split (0: all)")
    a = p.parse_args(argv)
    meta = convert(a.dataroot, a.version, a.out, a.history_s, a.future_s, a.lane_radius,
                   a.lane_resolution, a.splits, a.limit)
    print(json.dumps(meta["splits"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())

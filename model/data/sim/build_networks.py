"""Rebuild the committed SUMO networks from their plain XML sources.

Only this script needs the ``eclipse-sumo`` package (``netconvert``, ``netgenerate``); the
simulation itself runs on ``libsumo`` + ``sumolib`` and reads the committed ``*.net.xml``.

    .venv/bin/pip install eclipse-sumo==1.28.0
    .venv/bin/python -m model.data.sim.build_networks              # rebuild the three .net.xml
    .venv/bin/python -m model.data.sim.build_networks --regenerate-grid   # also redo grid.*.xml

The exact commands are printed as they run and listed in ``networks/README.md``.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

NETWORK_DIR = Path(__file__).resolve().parent / "networks"
COMMON = ["--no-turnarounds", "true", "--offset.disable-normalization", "true"]
# urban corners: 8 m kerb radius and finely sampled junction lanes, so turning vehicles yaw
# smoothly instead of by ~10 degrees at each of the default 5 shape points
URBAN = ["--default.junctions.radius", "8", "--junctions.internal-link-detail", "12",
         "--junctions.corner-detail", "8"]

NETCONVERT_JOBS: dict[str, list[str]] = {
    "highway": ["--node-files", "highway.nod.xml", "--edge-files", "highway.edg.xml",
                "--connection-files", "highway.con.xml"],
    "intersection": ["--node-files", "intersection.nod.xml", "--edge-files",
                     "intersection.edg.xml", "--tllogic-files", "intersection.tll.xml", *URBAN],
    "grid": ["--node-files", "grid.nod.xml", "--edge-files", "grid.edg.xml",
             "--connection-files", "grid.con.xml", "--tllogic-files", "grid.tll.xml", *URBAN],
}

GRID_NETGENERATE = ["--grid", "--grid.number", "3", "--grid.length", "150",
                    "--grid.attach-length", "120", "--default.lanenumber", "2",
                    "--default.speed", "13.89", "--tls.set", "A0,A1,A2,B0,B1,B2,C0,C1,C2",
                    "--tls.cycle.time", "60"]


def find_tool(name: str) -> str:
    """Path of a SUMO command-line tool: next to this interpreter (venv) or on PATH."""
    beside = Path(sys.executable).parent / name
    if beside.is_file():
        return str(beside)
    found = shutil.which(name)
    if found is None:
        raise FileNotFoundError(f"{name} not found; install it with `pip install "
                                f"eclipse-sumo==1.28.0` (only needed to rebuild networks)")
    return found


def run(cmd: list[str], cwd: Path) -> None:
    print("+", " ".join(Path(cmd[0]).name if i == 0 else c for i, c in enumerate(cmd)), flush=True)
    subprocess.run(cmd, cwd=cwd, check=True)


def regenerate_grid_sources(network_dir: Path) -> None:
    """netgenerate the grid, then export it as plain XML (grid.nod/edg/con/tll.xml)."""
    with tempfile.TemporaryDirectory() as tmp:
        raw = Path(tmp) / "grid_raw.net.xml"
        run([find_tool("netgenerate"), *GRID_NETGENERATE, *COMMON, "--output-file", str(raw)],
            network_dir)
        run([find_tool("netconvert"), "--sumo-net-file", str(raw), "--plain-output-prefix", "grid",
             "--offset.disable-normalization", "true"], network_dir)
    (network_dir / "grid.netccfg").unlink(missing_ok=True)


def build(network_dir: Path = NETWORK_DIR, regenerate_grid: bool = False) -> list[Path]:
    """Run netconvert for every network; returns the written ``.net.xml`` paths."""
    if regenerate_grid:
        regenerate_grid_sources(network_dir)
    out = []
    for name, inputs in NETCONVERT_JOBS.items():
        target = f"{name}.net.xml"
        run([find_tool("netconvert"), *inputs, *COMMON, "--output-file", target], network_dir)
        out.append(network_dir / target)
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--regenerate-grid", action="store_true",
                    help="re-run netgenerate for the grid and overwrite grid.*.xml")
    args = ap.parse_args(argv)
    for p in build(regenerate_grid=args.regenerate_grid):
        print("wrote", p)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""gcc and clang builds compute the same things: the built-in character, its graph and a plan.

Runs the essgraph tool of the main tree (gcc) and of the sanitizer tree (clang) on the same inputs and
compares what they print and write, bit for bit where it is data:
  1. `dataset info builtin --json`: every key (content_hash covers the bits of every position);
  2. the built-in character's graph with default parameters, built by each tool (`graph build --reuse`):
     `graph info --json`, every key but the timings (content_hash covers every edge cost, distance and
     first hop);
  3. `synth GRAPH --path walk_then_run.json` with each tool on its own graph: report.json but the
     timings, and every frame file and trajectory.svg byte for byte.
Exits 1 naming what differs, 77 (skipped) when the gcc tool is not built.
"""
import argparse
import filecmp
import json
import subprocess
import sys
import time
from pathlib import Path

TIMING_KEYS = {"timings_s", "build_seconds", "search_ms", "synthesis_ms", "seconds"}


def run(tool: Path, *args: str) -> str:
    started = time.monotonic()
    out = subprocess.run([str(tool), *args], check=True, capture_output=True, text=True).stdout
    print(f"  {tool} {' '.join(args)}: {time.monotonic() - started:.1f} s", flush=True)
    return out


def without_timings(value):
    if isinstance(value, dict):
        return {k: without_timings(v) for k, v in value.items() if k not in TIMING_KEYS}
    if isinstance(value, list):
        return [without_timings(v) for v in value]
    return value


def differences(a, b, where=""):
    """Paths at which two JSON values differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{where}.{k}: only in one" for k in sorted(set(a) ^ set(b))]
        for k in sorted(set(a) & set(b)):
            out += differences(a[k], b[k], f"{where}.{k}")
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        out = []
        for i, (x, y) in enumerate(zip(a, b)):
            out += differences(x, y, f"{where}[{i}]")
        return out
    return [] if a == b else [f"{where}: gcc {json.dumps(a)[:80]}, clang {json.dumps(b)[:80]}"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--gcc", type=Path, required=True, help="essgraph built by gcc (main tree)")
    ap.add_argument("--clang", type=Path, required=True, help="essgraph built by clang (sanitizer tree)")
    ap.add_argument("--gcc-graph", type=Path, required=True, help="the gcc tree's built-in graph (reused if current)")
    ap.add_argument("--clang-graph", type=Path, required=True, help="the clang tree's built-in graph (reused if current)")
    ap.add_argument("--path", type=Path, required=True, help="a path constraint file")
    ap.add_argument("--work", type=Path, required=True, help="scratch folder")
    a = ap.parse_args()
    if not a.gcc.is_file():
        print(f"SKIP: no gcc-built essgraph at {a.gcc} (build the main tree: scripts/build.sh)")
        return 77
    tools = {"gcc": (a.gcc, a.gcc_graph), "clang": (a.clang, a.clang_graph)}
    failures = []

    info = {name: json.loads(run(tool, "dataset", "info", "builtin", "--json")) for name, (tool, _) in tools.items()}
    failures += [f"dataset info{d}" for d in differences(info["gcc"], info["clang"])]

    graphs = {}
    for name, (tool, graph) in tools.items():
        run(tool, "graph", "build", "builtin", "--reuse", "--out", str(graph))
        graphs[name] = without_timings(json.loads(run(tool, "graph", "info", str(graph), "--json")))
    failures += [f"graph info{d}" for d in differences(graphs["gcc"], graphs["clang"])]

    reports = {}
    for name, (tool, graph) in tools.items():
        out = a.work / name
        subprocess.run(["rm", "-rf", str(out)], check=True)
        run(tool, "synth", str(graph), "--path", str(a.path), "--out", str(out))
        reports[name] = without_timings(json.loads((out / "report.json").read_text()))
    failures += [f"synth report.json{d}" for d in differences(reports["gcc"], reports["clang"])]
    files = sorted(p.name for p in (a.work / "gcc").iterdir() if p.name != "report.json")
    other = sorted(p.name for p in (a.work / "clang").iterdir() if p.name != "report.json")
    if files != other:
        failures.append(f"synth wrote different files: {len(files)} with gcc, {len(other)} with clang")
    else:
        _, mismatch, errors = filecmp.cmpfiles(a.work / "gcc", a.work / "clang", files, shallow=False)
        failures += [f"synth {f}: bytes differ" for f in mismatch + errors]

    print(f"dataset content_hash {info['gcc'].get('content_hash')} (gcc) {info['clang'].get('content_hash')} (clang); "
          f"graph content_hash {graphs['gcc'].get('content_hash')} (gcc) {graphs['clang'].get('content_hash')} "
          f"(clang); synth: {reports['gcc'].get('frames')} frames, {len(files)} files compared")
    for f in failures[:40]:
        print("DIFFERS:", f)
    if len(failures) > 40:
        print(f"... and {len(failures) - 40} more")
    print("FAIL" if failures else "OK: identical")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Checks of the container image and the Kubernetes deployment (docker/, deploy/) that need no container
engine and no cluster. Python 3 standard library + PyYAML (python3-yaml, in scripts/packages.txt).

  check_deploy.py [--repo DIR] [--build-dir DIR] [--binary FILE ...] static
      every manifest under deploy/ parses and has what Kubernetes requires; workloads, probes, ports,
      Services, HPA, PDB, NetworkPolicy and ConfigMap references agree with each other and with the
      server's flags; every kustomization's resources exist and parse; the Dockerfile installs the
      packages of scripts/packages.txt (through scripts/setup.sh) and its runtime packages are exactly
      those owning the shared libraries the built binaries load (ldd + dpkg -S, when built); the Envoy
      configuration names the headless Service; docker/compose.yaml agrees with the image.
  check_deploy.py ... render
      `kubectl kustomize` of the base and of every overlay, and the same checks on what they render;
      without kubectl: SKIP (exit 77) after checking the kustomizations' files.
  check_deploy.py ... --essgraph BIN --server BIN --client BIN [--seed-graph FILE] graph-store
      runs deploy/base/scripts/graphs.sh (the precompute Job, the init container) with the built tools
      and then essgraph-server on the store: every graph must be loaded from it, none built.

Exit codes: 0 all checks passed, 1 a check failed, 77 the part could not run here (reason printed).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

try:
    import yaml
except ImportError:  # pragma: no cover - reported as a failure, not a skip: packages.txt installs it
    print("FAIL: PyYAML is missing (Debian: python3-yaml, listed in scripts/packages.txt)")
    sys.exit(1)

SKIP = 77
POD_KINDS = {"Deployment", "StatefulSet", "DaemonSet", "Job", "Pod", "CronJob", "ReplicaSet"}
LONG_RUNNING = {"Deployment", "StatefulSet", "DaemonSet", "ReplicaSet"}
BASE_IMAGE_PACKAGES = {"libc6", "libstdc++6", "libgcc-s1"}  # in debian:bookworm-slim already
RUNTIME_TOOLS = {"jq"}  # runtime packages that are tools, not libraries of the binaries
BUILD_ONLY = {"build-essential", "cmake", "ninja-build", "pkg-config", "ccache", "git", "g++", "gcc", "make"}


class Checker:
    def __init__(self) -> None:
        self.failures: list[str] = []
        self.passed = 0

    def ok(self, cond: bool, what: str) -> bool:
        if cond:
            self.passed += 1
        else:
            self.failures.append(what)
            print(f"FAIL: {what}")
        return cond

    def fail(self, what: str) -> None:
        self.ok(False, what)

    def note(self, what: str) -> None:
        print(f"note: {what}")


# ---- reading ------------------------------------------------------------------------------------------

def load_yaml_docs(path: Path, c: Checker) -> list[dict] | None:
    try:
        docs = [d for d in yaml.safe_load_all(path.read_text()) if d is not None]
    except yaml.YAMLError as e:
        c.fail(f"{path}: does not parse as YAML: {e}")
        return None
    for d in docs:
        if not isinstance(d, dict):
            c.fail(f"{path}: a document is not a mapping")
            return None
    return docs


def server_flags(repo: Path) -> set[str]:
    """The long flags essgraph-server accepts (server/main.cpp)."""
    return option_names(repo / "server" / "main.cpp")


def option_names(source: Path) -> set[str]:
    names: set[str] = set()
    if not source.exists():
        return names
    for m in re.finditer(r'add_(?:option|flag)\(\s*"([^"]+)"', source.read_text()):
        for n in m.group(1).split(","):
            n = n.strip()
            if n.startswith("-"):
                names.add(n)
    return names


def flags_of(args: list[str]) -> dict[str, str | None]:
    """--flag value pairs of a command line (value None for a trailing flag)."""
    out: dict[str, str | None] = {}
    for i, a in enumerate(args):
        if a.startswith("-"):
            nxt = args[i + 1] if i + 1 < len(args) else None
            out[a] = None if nxt is None or nxt.startswith("-") else nxt
    return out


def packages_txt(repo: Path, c: Checker) -> list[str]:
    pkgs = []
    for n, line in enumerate((repo / "scripts" / "packages.txt").read_text().splitlines(), 1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        c.ok(re.fullmatch(r"[a-z0-9][a-z0-9+.-]+", s) is not None,
             f"scripts/packages.txt:{n}: '{s}' is not one Debian package name (setup.sh installs each line as one)")
        pkgs.append(s)
    return pkgs


# ---- Dockerfile --------------------------------------------------------------------------------------

class Instr:
    def __init__(self, cmd: str, args: str, line: int) -> None:
        self.cmd, self.args, self.line = cmd.upper(), args.strip(), line

    def exec_form(self) -> list[str] | None:
        try:
            v = json.loads(self.args)
            return v if isinstance(v, list) else None
        except json.JSONDecodeError:
            return None

    def words(self) -> list[str]:
        return self.exec_form() or shlex.split(self.args)


def parse_dockerfile(path: Path) -> list[list[Instr]]:
    """Stages (lists of instructions, the first one the FROM), continuation lines joined."""
    stages: list[list[Instr]] = []
    pending, start = "", 0
    for n, raw in enumerate(path.read_text().splitlines(), 1):
        line = raw.rstrip()
        if not pending and (not line.strip() or line.lstrip().startswith("#")):
            continue
        if pending and line.lstrip().startswith("#"):
            continue  # comment lines inside a continued instruction
        if not pending:
            start = n
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        full = (pending + line).strip()
        pending = ""
        cmd, _, args = full.partition(" ")
        ins = Instr(cmd, args, start)
        if ins.cmd == "FROM":
            stages.append([ins])
        elif stages:
            stages[-1].append(ins)
    return stages


def apt_installs(run_args: str) -> list[list[str]]:
    """Package lists of every `apt-get install` in a shell command."""
    out = []
    for seg in (s for line in run_args.splitlines() for s in re.split(r"&&|;|\|\|", line)):
        try:
            words = shlex.split(seg, comments=True)
        except ValueError:
            words = seg.split()
        for i, w in enumerate(words):
            if w in ("apt-get", "apt") and i + 1 < len(words) and "install" in words[i + 1:]:
                j = words.index("install", i + 1)
                out.append([x for x in words[j + 1:] if not x.startswith("-")])
                break
    return out


def check_dockerfile(repo: Path, c: Checker, binaries: list[Path]) -> dict:
    path = repo / "docker" / "Dockerfile"
    info: dict = {}
    if not c.ok(path.exists(), "docker/Dockerfile exists"):
        return info
    stages = parse_dockerfile(path)
    if not c.ok(len(stages) >= 2, "docker/Dockerfile is multi-stage (build + runtime)"):
        return info
    build, runtime = stages[0], stages[-1]
    c.ok(build[0].words()[0] == "debian:bookworm", f"build stage is FROM debian:bookworm (is {build[0].args})")
    c.ok(runtime[0].words()[0] == "debian:bookworm-slim",
         f"runtime stage is FROM debian:bookworm-slim (is {runtime[0].args})")
    build_name = build[0].words()[-1] if "AS" in [w.upper() for w in build[0].words()] else "0"

    # One source of truth: the build stage copies scripts/packages.txt and installs through it.
    pkgs = packages_txt(repo, c)
    for p in ("python3", "python3-yaml"):
        c.ok(p in pkgs, f"scripts/packages.txt lists {p} (these checks need it)")
    copies = [i for i in build if i.cmd == "COPY"]
    copied = [w for i in copies for w in i.words()[:-1]]
    c.ok("scripts/packages.txt" in copied, "the build stage COPYs scripts/packages.txt")
    runs = [i for i in build if i.cmd == "RUN"]
    via_setup = any(re.search(r"(^|[\s/])setup\.sh\b", i.args) for i in runs) and "scripts/setup.sh" in copied
    via_file = any("packages.txt" in i.args and apt_installs(i.args) for i in runs)
    c.ok(via_setup or via_file,
         "the build stage installs its packages through scripts/setup.sh or from scripts/packages.txt")
    for i in runs:
        for lst in apt_installs(i.args):
            literal = [p for p in lst if not p.startswith("$") and "packages.txt" not in p]
            c.ok(not literal, f"docker/Dockerfile:{i.line}: the build stage installs packages not read from "
                              f"scripts/packages.txt: {' '.join(literal)}")
    setup = (repo / "scripts" / "setup.sh").read_text()
    c.ok("packages.txt" in setup, "scripts/setup.sh reads scripts/packages.txt")
    for lst in apt_installs(setup):
        c.ok(all(p.startswith('"${') or p.startswith("${") for p in lst),
             f"scripts/setup.sh installs only what packages.txt lists (found: {' '.join(lst)})")
    info["packages"] = pkgs

    build_text = " ".join(i.args for i in runs)
    c.ok("-DCMAKE_BUILD_TYPE=Release" in build_text, "the build stage configures CMake in Release")
    c.ok(re.search(r"cmake\s+-S\s+/\S+", build_text) is not None and "cmake --build" in build_text,
         "the build stage configures the project's CMake and builds")
    targets = []
    for i in build:
        if i.cmd == "ARG" and i.args.startswith("ESSGRAPH_TARGETS="):
            targets = shlex.split(i.args.partition("=")[2])[0].split()
    for t in ("essgraph-server", "essgraph-client", "essgraph", "essgraph-load"):
        c.ok(t in targets, f"the image builds and carries {t} (ESSGRAPH_TARGETS)")
    info["targets"] = targets

    # Runtime stage: runtime libraries only, non-root, port, volume, health check.
    rt_pkgs = [p for i in runtime if i.cmd == "RUN" for lst in apt_installs(i.args) for p in lst]
    info["runtime_packages"] = rt_pkgs
    c.ok(bool(rt_pkgs), "the runtime stage installs its runtime libraries")
    for p in rt_pkgs:
        c.ok(not p.endswith("-dev") and p not in BUILD_ONLY, f"runtime package {p} is not a build-time package")
    c.ok(all(i.cmd != "COPY" or "--from=" not in i.args or f"--from={build_name}" in i.args
             for i in runtime), "the runtime stage copies only from the build stage")
    c.ok(any(i.cmd == "COPY" and f"--from={build_name}" in i.args for i in runtime),
         "the runtime stage copies the binaries from the build stage")
    users = [i.args for i in runtime if i.cmd == "USER"]
    c.ok(bool(users) and users[-1].split(":")[0] not in ("root", "0"), f"the runtime stage runs as non-root ({users})")
    info["uid"] = users[-1].split(":")[0] if users else None
    exposed = [w for i in runtime if i.cmd == "EXPOSE" for w in i.words()]
    c.ok("50051" in [e.split("/")[0] for e in exposed], "the image EXPOSEs the gRPC port 50051")
    volumes = [w for i in runtime if i.cmd == "VOLUME" for w in i.words()]
    info["volumes"] = volumes
    c.ok(bool(volumes), "the image declares a VOLUME")
    hc = [i for i in runtime if i.cmd == "HEALTHCHECK"]
    if c.ok(len(hc) == 1, "the image declares one HEALTHCHECK"):
        m = re.search(r"\bCMD\s+(.*)$", hc[0].args)
        cmd = Instr("CMD", m.group(1) if m else "", hc[0].line).words()
        c.ok(cmd[:1] == ["essgraph-client"] and "health" in cmd, f"HEALTHCHECK asks essgraph-client health ({cmd})")
        f = flags_of(cmd)
        c.ok(f.get("--server") == "localhost:50051", "HEALTHCHECK targets --server localhost:50051")
        c.ok("--deadline-s" in f, "HEALTHCHECK bounds the call with --deadline-s")
    entry = [i.words() for i in runtime if i.cmd == "ENTRYPOINT"]
    cmdl = [i.words() for i in runtime if i.cmd == "CMD"]
    c.ok(bool(entry) and entry[-1][:1] == ["essgraph-server"], "the ENTRYPOINT is essgraph-server")
    known = server_flags(repo)
    if cmdl:
        for fl in flags_of(cmdl[-1]):
            c.ok(fl in known, f"Dockerfile CMD flag {fl} is a flag of essgraph-server")
        cache = flags_of(cmdl[-1]).get("--cache-dir")
        info["cache_dir"] = cache
        c.ok(cache is not None and any(cache == v or cache.startswith(v.rstrip("/") + "/") for v in volumes),
             f"the default --cache-dir ({cache}) lies on a declared VOLUME ({volumes})")
        c.ok(flags_of(cmdl[-1]).get("--listen", "").endswith(":50051"), "the default --listen is on port 50051")

    check_runtime_libraries(rt_pkgs, binaries, c)
    return info


def check_runtime_libraries(rt_pkgs: list[str], binaries: list[Path], c: Checker) -> None:
    """The runtime packages are exactly those owning the shared objects the built binaries load."""
    present = [b for b in binaries if b.exists()]
    if not present:
        c.note("no built binaries given or found: the runtime library list is not compared with ldd")
        return
    if not shutil.which("ldd") or not shutil.which("dpkg"):
        c.note("ldd or dpkg missing: the runtime library list is not compared with the binaries")
        return
    loads: dict[Path, list[str]] = {}
    for b in present:
        out = subprocess.run(["ldd", str(b)], capture_output=True, text=True).stdout
        loads[b] = [m.group(1) for m in (re.search(r"=>\s*(/\S+)", line) for line in out.splitlines()) if m]
    paths = sorted({p for sos in loads.values() for so in sos for p in (so, os.path.realpath(so))})
    owner: dict[str, str] = {}
    # One dpkg -S for all of them (it is slow per call); lines read "package[:arch]: /path".
    r = subprocess.run(["dpkg", "-S", *paths], capture_output=True, text=True)
    for line in r.stdout.splitlines():
        pkgs, _, path = line.partition(": ")
        if path:
            owner[path.strip()] = pkgs.split(",")[0].split(":")[0].strip()
    needed: dict[str, set[str]] = {}
    for b, sos in loads.items():
        for so in sos:
            pkg = owner.get(so) or owner.get(os.path.realpath(so))
            if pkg is None:
                c.fail(f"{b.name} loads {so}, which no Debian package owns (a local build of a library?)")
                continue
            needed.setdefault(pkg, set()).add(f"{b.name}:{Path(so).name}")
    required = set(needed) - BASE_IMAGE_PACKAGES
    listed = set(rt_pkgs) - RUNTIME_TOOLS
    c.ok(not (required - listed), "the runtime stage installs every package the binaries' shared libraries come "
                                  f"from (missing: {sorted(required - listed)}, needed by "
                                  f"{sorted(x for p in required - listed for x in needed[p])})")
    c.ok(not (listed - required), f"the runtime stage installs no library the binaries do not load "
                                  f"(extra: {sorted(listed - required)})")
    print(f"ok: runtime libraries = packages of `ldd` of {', '.join(b.name for b in present)}")


# ---- .dockerignore -----------------------------------------------------------------------------------

def dockerignored(patterns: list[tuple[bool, str]], rel: str) -> bool:
    """Docker's rule, simplified: the last matching pattern wins; a pattern matching a parent folder
    excludes everything below it."""
    parts = rel.split("/")
    result = False
    for neg, pat in patterns:
        pat = pat.strip("/")
        rx = re.escape(pat).replace(r"\*\*/", "(.*/)?").replace(r"\*\*", ".*").replace(r"\*", "[^/]*").replace(r"\?", "[^/]")
        for k in range(1, len(parts) + 1):
            if re.fullmatch(rx, "/".join(parts[:k])):
                result = not neg
                break
    return result


def check_dockerignore(repo: Path, c: Checker) -> None:
    path = repo / ".dockerignore"
    if not c.ok(path.exists(), ".dockerignore exists at the top of the repository"):
        return
    pats = []
    for line in path.read_text().splitlines():
        s = line.strip()
        if s and not s.startswith("#"):
            pats.append((s.startswith("!"), s.lstrip("!")))
    for p in ("build", "build/server/essgraph-server", "build-release", "out", ".git", "core/CMakeFiles/x.o",
              "build/testdata/builtin_default.esg"):
        c.ok(dockerignored(pats, p), f".dockerignore keeps {p} out of the build context")
    top = (repo / "CMakeLists.txt").read_text()
    keep = ["CMakeLists.txt", "scripts/packages.txt", "scripts/setup.sh", "docs/examples/walk_then_run.json"]
    keep += re.findall(r"add_subdirectory\((\w+)\)", top)
    for p in keep:
        c.ok(not dockerignored(pats, p), f".dockerignore keeps {p} in the build context (the build needs it)")


# ---- kustomizations and manifests --------------------------------------------------------------------

def kustomization_dirs(deploy: Path) -> list[Path]:
    return sorted(p.parent for p in deploy.rglob("kustomization.yaml"))


def generator_files(k: dict) -> list[str]:
    out = []
    for g in (k.get("configMapGenerator") or []) + (k.get("secretGenerator") or []):
        for f in g.get("files") or []:
            out.append(f.split("=", 1)[-1])
    return out


def check_kustomizations(repo: Path, c: Checker) -> dict[Path, dict]:
    """Every resource, patch and generator file a kustomization names exists (and YAML ones parse)."""
    deploy = repo / "deploy"
    result = {}
    for d in kustomization_dirs(deploy):
        rel = d.relative_to(repo)
        docs = load_yaml_docs(d / "kustomization.yaml", c)
        if not docs:
            continue
        k = docs[0]
        result[d] = k
        if "components" in d.relative_to(deploy).parts:
            c.ok(k.get("kind") == "Component", f"{rel}/kustomization.yaml is a kustomize Component")
        else:
            c.ok(k.get("kind") == "Kustomization", f"{rel}/kustomization.yaml is a Kustomization")
        for comp in k.get("components") or []:
            target = (d / comp).resolve()
            c.ok((target / "kustomization.yaml").exists(), f"{rel}: component {comp} is a kustomization")
        for r in k.get("resources") or []:
            target = (d / r).resolve()
            if target.is_dir():
                c.ok((target / "kustomization.yaml").exists(), f"{rel}: resource {r} is a kustomization")
            elif c.ok(target.exists(), f"{rel}: resource {r} exists"):
                docs_r = load_yaml_docs(target, c)
                c.ok(bool(docs_r), f"{rel}: resource {r} parses and holds at least one object")
        for p in k.get("patches") or []:
            if "path" in p:
                if not c.ok((d / p["path"]).exists(), f"{rel}: patch {p['path']} exists"):
                    continue
                if "target" in p and isinstance(yaml.safe_load((d / p["path"]).read_text()), list):
                    # A JSON 6902 patch: a list of operations on the target.
                    ops = yaml.safe_load((d / p["path"]).read_text())
                    c.ok(all(isinstance(o, dict) and o.get("op") in {"add", "remove", "replace", "move", "copy", "test"}
                             and str(o.get("path", "")).startswith("/") for o in ops),
                         f"{rel}: patch {p['path']} is a list of JSON 6902 operations")
                else:
                    c.ok(load_yaml_docs(d / p["path"], c) is not None, f"{rel}: patch {p['path']} parses")
        for f in generator_files(k):
            c.ok((d / f).exists(), f"{rel}: generator file {f} exists")
    c.ok(bool(result), "deploy/ holds kustomizations")
    c.ok((deploy / "base" / "kustomization.yaml").exists(), "deploy/base is a kustomization")
    c.ok(any("overlays" in d.parts for d in result), "deploy/overlays holds an example overlay")
    return result


def manifest_files(repo: Path, kusts: dict[Path, dict]) -> list[Path]:
    """Every YAML file under deploy/ that is neither a kustomization nor a generator's input."""
    skip = set()
    for d, k in kusts.items():
        skip.add((d / "kustomization.yaml").resolve())
        for f in generator_files(k):
            skip.add((d / f).resolve())
        for p in k.get("patches") or []:  # JSON 6902 patches are operations, not manifests
            if "path" in p and "target" in p and isinstance(yaml.safe_load((d / p["path"]).read_text()), list):
                skip.add((d / p["path"]).resolve())
    files = sorted(list((repo / "deploy").rglob("*.yaml")) + list((repo / "deploy").rglob("*.yml")))
    return [f for f in files if f.resolve() not in skip]


def pod_spec(obj: dict) -> dict | None:
    kind = obj.get("kind")
    spec = obj.get("spec") or {}
    if kind == "Pod":
        return spec
    if kind == "CronJob":
        return (((spec.get("jobTemplate") or {}).get("spec") or {}).get("template") or {}).get("spec")
    if kind in POD_KINDS:
        return (spec.get("template") or {}).get("spec")
    return None


def pod_labels(obj: dict) -> dict:
    if obj.get("kind") == "Pod":
        return (obj.get("metadata") or {}).get("labels") or {}
    return (((obj.get("spec") or {}).get("template") or {}).get("metadata") or {}).get("labels") or {}


def image_name(image: str) -> str:
    """The repository's last path component: ghcr.io/x/essgraph:0.1.0 and registry:5000/essgraph -> essgraph."""
    last = image.split("@")[0].rsplit("/", 1)[-1]
    return last.split(":")[0]


def selects(selector: dict, labels: dict) -> bool:
    return bool(selector) and all(labels.get(k) == v for k, v in selector.items())


def check_objects(objs: list[tuple[str, dict]], c: Checker, repo: Path, where: str,
                  configmaps: set[str] | None = None) -> None:
    """Field and cross-reference checks over a set of objects (one kustomization's worth)."""
    known = server_flags(repo)
    by_kind: dict[str, list[dict]] = {}
    for src, o in objs:
        by_kind.setdefault(o.get("kind", ""), []).append(o)
        md = o.get("metadata") or {}
        c.ok(bool(o.get("apiVersion")) and bool(o.get("kind")) and bool(md.get("name")),
             f"{src}: {o.get('kind')} {md.get('name')} has apiVersion, kind and metadata.name")
    workloads = [o for o in objs if pod_spec(o[1]) is not None]
    services = by_kind.get("Service", [])
    claim_names = {o["metadata"]["name"] for o in by_kind.get("PersistentVolumeClaim", [])}

    for src, o in workloads:
        name = f"{src}: {o['kind']} {o['metadata']['name']}"
        ps = pod_spec(o) or {}
        sc = ps.get("securityContext") or {}
        containers = ps.get("containers") or []
        inits = ps.get("initContainers") or []
        c.ok(bool(containers), f"{name} has containers")
        for ct in containers + inits:
            cname = f"{name} container {ct.get('name')}"
            img = ct.get("image", "")
            c.ok(bool(img), f"{cname} has an image")
            c.ok(("@" in img or re.search(r":[^/]+$", img) is not None) and not img.endswith(":latest"),
                 f"{cname}: image {img} is pinned to a tag or digest")
            res = ct.get("resources") or {}
            for part in ("requests", "limits"):
                c.ok(all(k in (res.get(part) or {}) for k in ("cpu", "memory")),
                     f"{cname} sets resources.{part} for cpu and memory")
            csc = ct.get("securityContext") or {}
            c.ok(bool(csc.get("runAsNonRoot", sc.get("runAsNonRoot"))), f"{cname} runs as non-root (runAsNonRoot)")
            c.ok(csc.get("allowPrivilegeEscalation") is False, f"{cname} forbids privilege escalation")
            ports = ct.get("ports") or []
            if ct in containers and o["kind"] in LONG_RUNNING:
                c.ok(bool(ports), f"{cname} declares its ports")
            numbers = {p.get("containerPort") for p in ports}
            names = {p.get("name") for p in ports if p.get("name")}
            for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
                pr = ct.get(probe)
                if not pr:
                    continue
                for handler in ("grpc", "httpGet", "tcpSocket"):
                    if handler in pr:
                        port = pr[handler].get("port")
                        if handler == "grpc":
                            c.ok(isinstance(port, int), f"{cname} {probe}: a grpc probe's port is a number")
                        c.ok(port in numbers or port in names,
                             f"{cname} {probe}: port {port} is a port of the container ({sorted(numbers)})")
            for v in ct.get("volumeMounts") or []:
                c.ok(v.get("name") in {x.get("name") for x in ps.get("volumes") or []},
                     f"{cname}: volumeMount {v.get('name')} names a volume of the pod")
        for v in ps.get("volumes") or []:
            if "persistentVolumeClaim" in v:
                cn = v["persistentVolumeClaim"].get("claimName")
                c.ok(cn in claim_names, f"{name}: claim {cn} is defined ({sorted(claim_names)})")
            if "configMap" in v and configmaps is not None:
                cm = v["configMap"].get("name")
                c.ok(cm in configmaps, f"{name}: ConfigMap {cm} is defined ({sorted(configmaps)})")
        # Workload selectors select their own pods.
        sel = ((o.get("spec") or {}).get("selector") or {}).get("matchLabels")
        if o["kind"] in LONG_RUNNING:
            c.ok(selects(sel or {}, pod_labels(o)), f"{name}: spec.selector matches the pod template's labels")

    # The server: flags, probes, shutdown timing.
    servers = [(s, o) for s, o in workloads
               if any(image_name(ct.get("image", "")) == "essgraph" and ct.get("ports")
                      for ct in (pod_spec(o) or {}).get("containers") or [])]
    for src, o in servers:
        ps = pod_spec(o)
        for ct in ps["containers"]:
            if not ct.get("ports"):
                continue
            name = f"{src}: {o['kind']} {o['metadata']['name']} container {ct['name']}"
            args = ct.get("args") or []
            f = flags_of(args)
            for fl in f:
                c.ok(fl in known, f"{name}: {fl} is a flag of essgraph-server ({sorted(known)})")
            port = int((f.get("--listen") or ":50051").rsplit(":", 1)[1])
            c.ok(port in {p.get("containerPort") for p in ct["ports"]}, f"{name}: --listen port {port} is declared")
            for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
                pr = ct.get(probe) or {}
                c.ok("grpc" in pr and pr["grpc"].get("port") == port,
                     f"{name}: {probe} is a native gRPC probe on the listen port {port}")
            st = ct.get("startupProbe") or {}
            c.ok(st.get("periodSeconds", 10) * st.get("failureThreshold", 3) >= 600,
                 f"{name}: the startupProbe allows at least 10 minutes for graphs to load or build")
            grace = float(f.get("--shutdown-grace") or 5)
            pre = (((ct.get("lifecycle") or {}).get("preStop") or {}).get("exec") or {}).get("command") or []
            pre_sleep = float(pre[1]) if len(pre) == 2 and pre[0] == "sleep" else None
            if c.ok(pre_sleep is not None, f"{name}: preStop is `sleep N` (lets endpoint removal propagate)"):
                tgps = ps.get("terminationGracePeriodSeconds", 30)
                c.ok(tgps > pre_sleep + grace + 1,
                     f"{name}: terminationGracePeriodSeconds {tgps} > preStop {pre_sleep} + --shutdown-grace "
                     f"{grace} + 1 s (the server's forced stop)")
            lv = ct.get("livenessProbe") or {}
            window = (lv.get("failureThreshold", 3) - 1) * lv.get("periodSeconds", 10)
            c.ok(window > grace + 1, f"{name}: liveness needs {window} s of failures, more than the drain "
                                     f"({grace} + 1 s), so it cannot cut a drain short")
            mounts = {m["mountPath"]: m for m in ct.get("volumeMounts") or []}
            cache = f.get("--cache-dir") or ""
            c.ok(any(cache == p or cache.startswith(p.rstrip("/") + "/") for p in mounts),
                 f"{name}: --cache-dir {cache} is on a mounted volume")
            ds = f.get("--datasets")
            if ds:
                c.ok(str(Path(ds).parent) in mounts, f"{name}: the --datasets file's folder is mounted")

    # Services select pods and target their ports.
    for o in services:
        sel = (o.get("spec") or {}).get("selector") or {}
        pods = [w for _, w in workloads if selects(sel, pod_labels(w))]
        name = f"{where}: Service {o['metadata']['name']}"
        if not c.ok(bool(pods), f"{name} selects some workload's pods"):
            continue
        for sp in (o.get("spec") or {}).get("ports") or []:
            tp = sp.get("targetPort", sp.get("port"))
            cps = [p for w in pods for ct in (pod_spec(w) or {}).get("containers") or [] for p in ct.get("ports") or []]
            c.ok(any(tp in (p.get("containerPort"), p.get("name")) for p in cps),
                 f"{name}: targetPort {tp} is a container port of the selected pods")
    headless = [o for o in services if (o.get("spec") or {}).get("clusterIP") == "None"]
    c.ok(bool(headless), f"{where}: a headless Service (clusterIP: None) for client-side balancing")
    for o in headless:
        sel = o["spec"].get("selector") or {}
        c.ok(any(selects(sel, pod_labels(w)) for _, w in servers),
             f"{where}: headless Service {o['metadata']['name']} selects the essgraph-server pods")

    deployments = {o["metadata"]["name"] for o in by_kind.get("Deployment", [])}
    for o in by_kind.get("HorizontalPodAutoscaler", []):
        ref = o["spec"].get("scaleTargetRef") or {}
        c.ok(ref.get("kind") == "Deployment" and ref.get("name") in deployments,
             f"{where}: HPA {o['metadata']['name']} scales an existing Deployment ({ref.get('name')})")
        c.ok(1 <= o["spec"].get("minReplicas", 1) <= o["spec"].get("maxReplicas", 0), f"{where}: HPA replica bounds")
        target = next((d for d in by_kind.get("Deployment", []) if d["metadata"]["name"] == ref.get("name")), None)
        if target is not None:
            c.ok("replicas" not in target["spec"],
                 f"{where}: Deployment {ref.get('name')} leaves replicas to its HPA (an apply would reset them)")
    c.ok(bool(by_kind.get("HorizontalPodAutoscaler")), f"{where}: a HorizontalPodAutoscaler")
    for o in by_kind.get("PodDisruptionBudget", []):
        sel = (o["spec"].get("selector") or {}).get("matchLabels") or {}
        c.ok(any(selects(sel, pod_labels(w)) for _, w in workloads if w["kind"] in LONG_RUNNING),
             f"{where}: PDB {o['metadata']['name']} selects a workload's pods")
    c.ok(any(any(selects((p["spec"].get("selector") or {}).get("matchLabels") or {}, pod_labels(w)) for _, w in servers)
             for p in by_kind.get("PodDisruptionBudget", [])), f"{where}: a PodDisruptionBudget covers the servers")
    for o in by_kind.get("NetworkPolicy", []):
        sel = (o["spec"].get("podSelector") or {}).get("matchLabels") or {}
        pods = [w for _, w in workloads if selects(sel, pod_labels(w))]
        name = f"{where}: NetworkPolicy {o['metadata']['name']}"
        c.ok(bool(pods) or not sel, f"{name} selects some pods")
        for rule in o["spec"].get("ingress") or []:
            for p in rule.get("ports") or []:
                cps = {q.get("containerPort") for w in pods for ct in (pod_spec(w) or {}).get("containers") or []
                       for q in ct.get("ports") or []} | {q.get("name") for w in pods for ct in
                                                        (pod_spec(w) or {}).get("containers") or [] for q in ct.get("ports") or []}
                c.ok(p.get("port") in cps, f"{name}: admitted port {p.get('port')} is a port of the selected pods")
    c.ok(any(any(selects((n["spec"].get("podSelector") or {}).get("matchLabels") or {}, pod_labels(w))
                 for _, w in servers) and any((r.get("ports") or []) for r in n["spec"].get("ingress") or [])
             for n in by_kind.get("NetworkPolicy", [])), f"{where}: a NetworkPolicy admits the servers' gRPC port")


def check_datasets_file(text: str, c: Checker, where: str) -> int:
    """The datasets file is what the server accepts; returns its number of entries."""
    try:
        j = json.loads(text)
    except json.JSONDecodeError as e:
        c.fail(f"{where}: datasets file is not JSON: {e}")
        return -1
    if not c.ok(isinstance(j, dict) and isinstance(j.get("datasets"), list),
                f"{where}: datasets file is {{\"datasets\": [...]}}"):
        return -1
    names = []
    for d in j["datasets"]:
        ok = isinstance(d, dict) and isinstance(d.get("name"), str) and isinstance(d.get("spec"), str)
        if c.ok(ok, f"{where}: every dataset has string name and spec ({d})"):
            names.append(d["name"])
            c.ok(d["spec"] == "builtin" or d["spec"].startswith("/"),
                 f"{where}: spec {d['spec']} is absolute (relative specs resolve against the ConfigMap's folder)")
    c.ok("builtin" not in names, f"{where}: 'builtin' is not listed (the server always adds it; twice is an error)")
    c.ok(len(names) == len(set(names)), f"{where}: dataset names are unique")
    return len(j["datasets"])


def job_env(o: dict) -> dict[str, str]:
    env = {}
    for ct in o["spec"]["template"]["spec"].get("containers") or []:
        for e in ct.get("env") or []:
            if "value" in e:
                env[e["name"]] = str(e["value"])
    return env


def check_sharded_jobs(jobs: list[dict], n_datasets: int, c: Checker, where: str) -> None:
    """The sharded precompute (deploy/components/sharded-precompute): one knob, the shard count, agrees
    everywhere; the dataset index exists."""
    comp = lambda o: (o["metadata"].get("labels") or {}).get("app.kubernetes.io/component")
    shards = [o for o in jobs if comp(o) == "precompute-shards"]
    assemble = [o for o in jobs if comp(o) == "precompute-assemble"]
    if not shards and not assemble:
        return
    c.ok(len(shards) == 1 and len(assemble) == 1, f"{where}: the sharded precompute has one shard Job and one assemble Job")
    for o in shards:
        s, env = o["spec"], job_env(o)
        name = f"{where}: Job {o['metadata']['name']}"
        c.ok(s.get("completionMode") == "Indexed", f"{name} is an Indexed Job (the shard from JOB_COMPLETION_INDEX)")
        c.ok(str(s.get("completions")) == env.get("ESSGRAPH_SHARDS") == str(s.get("parallelism")),
             f"{name}: completions {s.get('completions')}, parallelism {s.get('parallelism')} and ESSGRAPH_SHARDS "
             f"{env.get('ESSGRAPH_SHARDS')} agree")
        for pre in [o for o in jobs if comp(o) == "precompute"]:
            c.ok(job_env(pre).get("ESSGRAPH_SHARDED_DATASET") == env.get("ESSGRAPH_SHARD_DATASET"),
                 f"{where}: the per-dataset precompute skips the sharded dataset")
        for a in assemble:
            c.ok(job_env(a).get("ESSGRAPH_SHARDS") == env.get("ESSGRAPH_SHARDS"),
                 f"{where}: the assemble Job's ESSGRAPH_SHARDS is the shard count")
            c.ok(job_env(a).get("ESSGRAPH_SHARD_DATASET") == env.get("ESSGRAPH_SHARD_DATASET"),
                 f"{where}: both sharded Jobs work on one dataset")
        if n_datasets >= 0:
            c.ok(0 <= int(env.get("ESSGRAPH_SHARD_DATASET", "-1")) <= n_datasets,
                 f"{name}: ESSGRAPH_SHARD_DATASET {env.get('ESSGRAPH_SHARD_DATASET')} names a dataset (0-{n_datasets})")
    for o in shards + assemble:
        vols = [v for v in o["spec"]["template"]["spec"].get("volumes") or [] if "persistentVolumeClaim" in v]
        c.ok(bool(vols), f"{where}: Job {o['metadata']['name']} writes to a PersistentVolumeClaim")


def check_jobs(objs: list[dict], n_datasets: int, c: Checker, where: str) -> None:
    all_jobs = [o for o in objs if o.get("kind") == "Job"]
    check_sharded_jobs(all_jobs, n_datasets, c, where)
    jobs = [o for o in all_jobs if (o["metadata"].get("labels") or {}).get("app.kubernetes.io/component") == "precompute"]
    c.ok(bool(jobs), f"{where}: a Job precomputes the graphs")
    for o in jobs:
        s = o["spec"]
        c.ok(s.get("completionMode") == "Indexed", f"{where}: Job {o['metadata']['name']} is an Indexed Job")
        if n_datasets >= 0:
            c.ok(s.get("completions") == n_datasets + 1,
                 f"{where}: Job {o['metadata']['name']} has completions {s.get('completions')} = 1 + "
                 f"{n_datasets} datasets (index 0 is builtin)")
        vols = [v for v in (s.get("template") or {}).get("spec", {}).get("volumes") or [] if "persistentVolumeClaim" in v]
        c.ok(bool(vols), f"{where}: Job {o['metadata']['name']} writes to a PersistentVolumeClaim")


def check_envoy(envoy_text: str, objs: list[dict], c: Checker, where: str) -> None:
    try:
        cfg = yaml.safe_load(envoy_text)
    except yaml.YAMLError as e:
        c.fail(f"{where}: the Envoy configuration does not parse as YAML: {e}")
        return
    c.ok(isinstance(cfg, dict), f"{where}: the Envoy configuration parses as YAML")
    sr = (cfg or {}).get("static_resources") or {}
    clusters = {cl.get("name"): cl for cl in sr.get("clusters") or []}
    services = {o["metadata"]["name"]: o for o in objs if o.get("kind") == "Service"}
    headless = {n: o for n, o in services.items() if (o.get("spec") or {}).get("clusterIP") == "None"}
    routes = [r for ln in sr.get("listeners") or [] for fc in ln.get("filter_chains") or []
              for f in fc.get("filters") or []
              for vh in (((f.get("typed_config") or {}).get("route_config") or {}).get("virtual_hosts") or [])
              for r in vh.get("routes") or []]
    c.ok(bool(routes), f"{where}: the Envoy configuration has routes")
    for r in routes:
        cl = (r.get("route") or {}).get("cluster")
        c.ok(cl in clusters, f"{where}: Envoy route to cluster {cl} names a defined cluster")
    synth = [r for r in routes if (r.get("match") or {}).get("prefix") == "/essgraph.v1.EssGraph/"]
    if c.ok(len(synth) == 1, f"{where}: Envoy routes the essgraph.v1.EssGraph service"):
        ra = synth[0]["route"]
        c.ok(ra.get("timeout") in ("0s", 0), f"{where}: the EssGraph route has no timeout (streams are long-lived)")
        hp = ra.get("hash_policy") or []
        c.ok(any((h.get("header") or {}).get("header_name") == "x-essgraph-dataset" for h in hp),
             f"{where}: the EssGraph route hashes on the x-essgraph-dataset header")
        cl = clusters.get(ra.get("cluster")) or {}
        ring = cl.get("lb_policy") == "RING_HASH" or any(
            "ring_hash" in ((p.get("typed_extension_config") or {}).get("name") or "")
            for p in (cl.get("load_balancing_policy") or {}).get("policies") or [])
        c.ok(ring, f"{where}: the EssGraph cluster balances with a ring hash")
        c.ok(any("grpc_health_check" in h for h in cl.get("health_checks") or []),
             f"{where}: the EssGraph cluster health-checks with grpc.health.v1")
        h2 = ((cl.get("typed_extension_protocol_options") or {}).get(
            "envoy.extensions.upstreams.http.v3.HttpProtocolOptions") or {})
        c.ok("http2_protocol_options" in (h2.get("explicit_http_config") or {}),
             f"{where}: Envoy speaks HTTP/2 to the servers")
    for name, cl in clusters.items():
        for ep in (cl.get("load_assignment") or {}).get("endpoints") or []:
            for lb in ep.get("lb_endpoints") or []:
                sa = (((lb.get("endpoint") or {}).get("address") or {}).get("socket_address") or {})
                host = sa.get("address", "").split(".")[0]
                svc = headless.get(host)
                if c.ok(svc is not None, f"{where}: Envoy cluster {name} targets the headless Service "
                                         f"({sa.get('address')}; headless Services: {sorted(headless)})"):
                    ports = [p.get("port") for p in svc["spec"].get("ports") or []]
                    c.ok(sa.get("port_value") in ports, f"{where}: Envoy cluster {name} uses the Service's port {ports}")
                c.ok(cl.get("type") == "STRICT_DNS",
                     f"{where}: Envoy cluster {name} resolves every replica (STRICT_DNS)")
    # The router listens where its Deployment says.
    listen_ports = {((ln.get("address") or {}).get("socket_address") or {}).get("port_value")
                    for ln in sr.get("listeners") or []}
    routers = [o for o in objs if pod_spec(o) is not None and any(
        "envoy" in ct.get("image", "") for ct in pod_spec(o).get("containers") or [])]
    if c.ok(bool(routers), f"{where}: an Envoy Deployment runs the configuration"):
        for o in routers:
            for ct in pod_spec(o)["containers"]:
                ports = {p.get("containerPort") for p in ct.get("ports") or []}
                c.ok(ports <= listen_ports, f"{where}: Envoy container ports {sorted(ports)} are its listeners")


def check_compose(repo: Path, c: Checker, info: dict) -> None:
    path = repo / "docker" / "compose.yaml"
    if not c.ok(path.exists(), "docker/compose.yaml exists"):
        return
    docs = load_yaml_docs(path, c)
    if not docs:
        return
    svcs = docs[0].get("services") or {}
    server, load = svcs.get("server"), svcs.get("load")
    if not c.ok(server is not None and load is not None, "compose defines the services server and load"):
        return
    b = server.get("build") or {}
    ctx = (path.parent / b.get("context", ".")).resolve()
    c.ok(ctx == repo.resolve(), f"compose builds with the repository as context ({ctx})")
    c.ok((ctx / b.get("dockerfile", "Dockerfile")).resolve() == (repo / "docker" / "Dockerfile").resolve(),
         "compose builds docker/Dockerfile")
    known = server_flags(repo)
    f = flags_of([str(x) for x in server.get("command") or []])
    for fl in f:
        c.ok(fl in known, f"compose server: {fl} is a flag of essgraph-server")
    targets = [str(v).split(":", 1)[1] for v in server.get("volumes") or [] if ":" in str(v)]
    c.ok(any(t in (info.get("volumes") or []) for t in targets),
         f"compose mounts the store volume at the image's VOLUME ({targets} vs {info.get('volumes')})")
    cache = f.get("--cache-dir") or info.get("cache_dir") or ""
    c.ok(any(cache.startswith(t.rstrip("/") + "/") or cache == t for t in targets),
         f"compose: --cache-dir {cache} is on the mounted volume")
    c.ok(any(str(p).split(":")[-1] == "50051" for p in server.get("ports") or []), "compose publishes port 50051")
    grace = float(f.get("--shutdown-grace") or 5)
    sgp = str(server.get("stop_grace_period", "10s"))
    m = re.fullmatch(r"(\d+)s", sgp)
    c.ok(m is not None and int(m.group(1)) > grace + 1, f"compose stop_grace_period {sgp} > --shutdown-grace {grace} + 1 s")
    c.ok("load" in (load.get("profiles") or []), "compose runs the load generator on demand (profile load)")
    c.ok((load.get("entrypoint") or [None])[0] == "essgraph-load", "compose load runs essgraph-load")
    c.ok(((load.get("depends_on") or {}).get("server") or {}).get("condition") == "service_healthy",
         "compose load waits for a healthy server")
    lf = flags_of([str(x) for x in load.get("command") or []])
    c.ok(lf.get("--server") == "server:50051", "compose load targets server:50051")
    load_src = repo / "client" / "load_main.cpp"
    lknown = option_names(load_src)
    if lknown:
        for fl in lf:
            c.ok(fl in lknown, f"compose load: {fl} is a flag of essgraph-load ({load_src.name})")
    else:
        c.note("client/load_main.cpp not found: compose's essgraph-load flags are not checked")
    p = lf.get("--path") or ""
    m = re.search(r"/usr/share/essgraph/examples/([\w.]+)", p)
    if m:
        c.ok((repo / "docs" / "examples" / m.group(1)).exists(), f"compose load's --path {m.group(1)} is in docs/examples")


def static_part(repo: Path, binaries: list[Path], c: Checker) -> None:
    info = check_dockerfile(repo, c, binaries)
    check_dockerignore(repo, c)
    check_compose(repo, c, info)
    kusts = check_kustomizations(repo, c)
    files = manifest_files(repo, kusts)
    all_objs: list[tuple[str, dict]] = []
    for f in files:
        docs = load_yaml_docs(f, c)
        if docs is None:
            continue
        c.ok(bool(docs), f"{f.relative_to(repo)} holds at least one object")
        for d in docs:
            all_objs.append((str(f.relative_to(repo)), d))
    print(f"ok: {len(files)} manifest files, {len(all_objs)} objects parsed")
    # Every manifest of the base is part of it.
    base = repo / "deploy" / "base"
    k = kusts.get(base, {})
    listed = {(base / r).resolve() for r in k.get("resources") or []}
    for f in files:
        if f.parent == base:
            c.ok(f.resolve() in listed, f"{f.relative_to(repo)} is listed in deploy/base/kustomization.yaml")
    # The base's objects, checked together (generated ConfigMaps by their generator names).
    base_objs = [(s, o) for s, o in all_objs if Path(s).parent == Path("deploy/base")]
    cms = {g["name"] for g in k.get("configMapGenerator") or []}
    check_objects(base_objs, c, repo, "deploy/base", configmaps=cms)
    # Everything else (patches, extra pods) is checked field by field.
    rest = [(s, o) for s, o in all_objs if Path(s).parent != Path("deploy/base")]
    for s, o in rest:
        md = o.get("metadata") or {}
        c.ok(bool(o.get("apiVersion")) and bool(o.get("kind")) and bool(md.get("name")),
             f"{s}: {o.get('kind')} {md.get('name')} has apiVersion, kind and metadata.name")
        ps = pod_spec(o)
        if ps and ps.get("containers") and all("image" in ct for ct in ps["containers"]):
            # A complete pod (not a patch): images and non-root.
            for ct in ps["containers"]:
                c.ok(bool(ct.get("image")), f"{s}: container {ct.get('name')} has an image")
            c.ok(bool((ps.get("securityContext") or {}).get("runAsNonRoot")), f"{s}: {md.get('name')} runs as non-root")
            for v in ps.get("volumes") or []:
                if "persistentVolumeClaim" in v:
                    claims = {o2["metadata"]["name"] for _, o2 in base_objs if o2.get("kind") == "PersistentVolumeClaim"}
                    c.ok(v["persistentVolumeClaim"]["claimName"] in claims, f"{s}: claims the base's store")
    # Datasets file, Job indices, graph script, Envoy.
    ds_text = (base / "config" / "datasets.json").read_text()
    n = check_datasets_file(ds_text, c, "deploy/base/config/datasets.json")
    check_jobs([o for _, o in base_objs], n, c, "deploy/base")
    check_envoy((base / "config" / "envoy.yaml").read_text(), [o for _, o in base_objs], c, "deploy/base")
    check_graph_script(repo, [o for _, o in base_objs], c)
    # The image's VOLUME is exactly where the pods mount the store (an image volume nested under another
    # mount would hide it).
    for s, o in base_objs:
        ps = pod_spec(o)
        if not ps:
            continue
        for ct in (ps.get("containers") or []) + (ps.get("initContainers") or []):
            if image_name(ct.get("image", "")) == "essgraph":
                for m in ct.get("volumeMounts") or []:
                    vol = next((v for v in ps.get("volumes") or [] if v.get("name") == m.get("name")), {})
                    if "persistentVolumeClaim" in vol:
                        c.ok(m["mountPath"] in (info.get("volumes") or []),
                             f"{s}: {ct['name']} mounts the store at the image's VOLUME {info.get('volumes')}")
                if info.get("uid") and ct in ps.get("containers", []):
                    uid = (ct.get("securityContext") or {}).get("runAsUser", (ps.get("securityContext") or {}).get("runAsUser"))
                    c.ok(str(uid) == str(info["uid"]), f"{s}: {ct['name']} runs as the image's user {info['uid']} (is {uid})")
    docs_md = repo / "docs" / "deploy.md"
    if c.ok(docs_md.exists(), "docs/deploy.md exists"):
        c.ok("x-essgraph-dataset" in docs_md.read_text(), "docs/deploy.md documents the x-essgraph-dataset header")


def check_graph_script(repo: Path, objs: list[dict], c: Checker) -> None:
    script = repo / "deploy" / "base" / "scripts" / "graphs.sh"
    if not c.ok(script.exists(), "deploy/base/scripts/graphs.sh exists"):
        return
    if shutil.which("bash"):
        r = subprocess.run(["bash", "-n", str(script)], capture_output=True, text=True)
        c.ok(r.returncode == 0, f"graphs.sh is valid bash: {r.stderr.strip()}")
    text = script.read_text()
    m_ds = re.search(r'ESSGRAPH_DATASETS:-([^}]+)\}', text)
    m_cd = re.search(r'ESSGRAPH_CACHE_DIR:-([^}]+)\}', text)
    for o in objs:
        ps = pod_spec(o)
        if not ps:
            continue
        for ct in ps.get("containers") or []:
            f = flags_of(ct.get("args") or [])
            if "--cache-dir" in f:
                c.ok(m_cd is not None and m_cd.group(1) == f["--cache-dir"],
                     f"graphs.sh's default cache dir is the server's --cache-dir {f['--cache-dir']}")
                c.ok(m_ds is not None and m_ds.group(1) == f.get("--datasets"),
                     f"graphs.sh's default datasets file is the server's --datasets {f.get('--datasets')}")
        for ct in (ps.get("containers") or []) + (ps.get("initContainers") or []):
            cmd = ct.get("command") or []
            if any("graphs.sh" in x for x in cmd):
                mode = cmd[-1]
                c.ok(mode in ("precompute", "wait", "list"), f"{o['metadata']['name']}/{ct['name']}: graphs.sh {mode}")
                path = next(x for x in cmd if "graphs.sh" in x)
                mounted = {m["mountPath"] for m in ct.get("volumeMounts") or []}
                c.ok(str(Path(path).parent) in mounted, f"{o['metadata']['name']}/{ct['name']}: {path} is mounted")
                if mode == "precompute":
                    c.ok(o.get("kind") == "Job", "graphs.sh precompute runs in the Job")


# ---- render ------------------------------------------------------------------------------------------

def render_checked(kubectl: str, path: Path, where: str, repo: Path, c: Checker) -> tuple[list[dict], dict] | None:
    """`kubectl kustomize path`, then the checks every rendering gets (objects, datasets file, Jobs); the
    objects and the ConfigMaps by name, or None if it does not render."""
    try:
        r = subprocess.run([kubectl, "kustomize", str(path)], capture_output=True, text=True, timeout=180)
    except subprocess.TimeoutExpired:
        c.fail(f"kubectl kustomize {where} timed out")
        return None
    if not c.ok(r.returncode == 0, f"kubectl kustomize {where} renders: {r.stderr.strip()[:2000]}"):
        return None
    objs = [o for o in yaml.safe_load_all(r.stdout) if o]
    print(f"ok: kubectl kustomize {where}: {len(objs)} objects")
    cms = {o["metadata"]["name"]: o for o in objs if o.get("kind") == "ConfigMap"}
    check_objects([(where, o) for o in objs], c, repo, where, configmaps=set(cms))
    ds = next((o for n, o in cms.items() if n.startswith("essgraph-datasets")), None)
    n = check_datasets_file(ds["data"]["datasets.json"], c, f"{where} (rendered)") if ds else -1
    c.ok(ds is not None, f"{where}: the datasets ConfigMap is rendered")
    check_jobs(objs, n, c, where)
    return objs, cms


def render_with_component(repo: Path, overlay: Path, comp: Path, kubectl: str, c: Checker) -> None:
    """An overlay with a component added, rendered from a copy of deploy/ (the repository is not touched),
    and checked: what a user gets who adds the component to that overlay."""
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / "deploy"
        shutil.copytree(repo / "deploy", copy)
        o = copy / overlay.relative_to(repo / "deploy")
        k = yaml.safe_load((o / "kustomization.yaml").read_text())
        k.setdefault("components", []).append(os.path.relpath(copy / comp.relative_to(repo / "deploy"), o))
        (o / "kustomization.yaml").write_text(yaml.safe_dump(k))
        where = f"{overlay.relative_to(repo)} + {comp.relative_to(repo)}"
        rendered = render_checked(kubectl, o, where, repo, c)
        if rendered:
            c.ok(any((x["metadata"].get("labels") or {}).get("app.kubernetes.io/component") == "precompute-shards"
                     for x in rendered[0] if x.get("kind") == "Job"), f"{where}: the shard Job is rendered")


def render_part(repo: Path, c: Checker) -> int:
    kusts = check_kustomizations(repo, c)
    kubectl = shutil.which("kubectl")
    if not kubectl:
        print("SKIP: kubectl is not on PATH, so the kustomizations are not rendered; every resource, patch "
              "and generator file they name was checked to exist and parse instead")
        return SKIP
    for d in kusts:
        rel = d.relative_to(repo)
        if kusts[d].get("kind") == "Component":
            continue  # rendered as part of the overlays that use it
        rendered = render_checked(kubectl, d, str(rel), repo, c)
        if not rendered:
            continue
        objs, cms = rendered
        envoy = next((o for n_, o in cms.items() if "envoy.yaml" in (o.get("data") or {})), None)
        if c.ok(envoy is not None, f"{rel}: the Envoy ConfigMap is rendered"):
            check_envoy(envoy["data"]["envoy.yaml"], objs, c, str(rel))
        if "overlays" in d.parts:
            k = kusts[d]
            for comp_dir in (dd for dd in kusts if kusts[dd].get("kind") == "Component"):
                render_with_component(repo, d, comp_dir, kubectl, c)
            if k.get("namespace"):
                cluster_scoped = {"Namespace", "ClusterRole", "ClusterRoleBinding", "PersistentVolume", "StorageClass"}
                c.ok(all((o.get("metadata") or {}).get("namespace") == k["namespace"]
                         for o in objs if o.get("kind") not in cluster_scoped),
                     f"{rel}: every namespaced object is in {k['namespace']}")
                c.ok(any(o.get("kind") == "Namespace" and o["metadata"]["name"] == k["namespace"] for o in objs),
                     f"{rel}: the overlay creates its namespace {k['namespace']}")
    return 0


# ---- graph store contract ----------------------------------------------------------------------------

def graph_store_part(repo: Path, args: argparse.Namespace, c: Checker) -> int:
    tools = {"essgraph": args.essgraph, "essgraph-server": args.server, "essgraph-client": args.client}
    missing = [n for n, p in tools.items() if not p or not Path(p).exists()]
    for exe in ("bash", "jq"):
        if not shutil.which(exe):
            missing.append(exe)
    if missing:
        print(f"SKIP: needs {', '.join(missing)} (built binaries, and bash + jq as in the image) to run graphs.sh")
        return SKIP
    script = repo / "deploy" / "base" / "scripts" / "graphs.sh"
    with tempfile.TemporaryDirectory(prefix="essgraph-graph-store-") as tmp:
        t = Path(tmp)
        store, etc = t / "store", t / "etc"
        (store / "cache").mkdir(parents=True)
        (store / "datasets").mkdir()
        etc.mkdir()
        env = dict(os.environ)
        bindir = t / "bin"
        bindir.mkdir()
        for n, p in tools.items():
            (bindir / n).symlink_to(Path(p).resolve())
        env.update(PATH=f"{bindir}:{env.get('PATH', '')}", ESSGRAPH_CACHE_DIR=str(store / "cache"),
                   ESSGRAPH_DATASETS=str(etc / "datasets.json"), ESSGRAPH_THREADS="2")
        # A second, small dataset: 40 frames of the built-in walk as OBJ files, named by a relative spec
        # (the server and graphs.sh resolve it against the datasets file's folder).
        r = subprocess.run([args.essgraph, "dataset", "export", "builtin", "--clip", "walk", "--first", "0",
                            "--last", "39", "--out", str(store / "datasets" / "walk40")], capture_output=True, text=True)
        if not c.ok(r.returncode == 0, f"essgraph dataset export: {r.stderr.strip()}"):
            return 0
        (etc / "datasets.json").write_text(json.dumps({"datasets": [{"name": "walk40", "spec": "../store/datasets/walk40"}]}))
        # Seed builtin's graph (built once by the ctest fixture) under the server's name for it.
        if args.seed_graph and Path(args.seed_graph).exists():
            r = subprocess.run([args.essgraph, "dataset", "info", "builtin", "--json"], capture_output=True, text=True)
            h = json.loads(r.stdout)["content_hash"]
            shutil.copy(args.seed_graph, store / "cache" / f"builtin-{h}.esg")
        else:
            c.note("no seed graph: index 0 builds the built-in character's graph (tens of seconds)")

        def run(mode: str, index: int | None = None, **extra: str) -> subprocess.CompletedProcess:
            e = dict(env, **extra)
            if index is not None:
                e["JOB_COMPLETION_INDEX"] = str(index)
            return subprocess.run(["bash", str(script), mode], env=e, capture_output=True, text=True, timeout=600)

        r = run("list")
        rows = [line.split("\t") for line in r.stdout.splitlines()]
        c.ok(r.returncode == 0 and [x[1] for x in rows] == ["builtin", "walk40"],
             f"graphs.sh list: index 0 = builtin, 1 = walk40 ({r.stdout.strip()} {r.stderr.strip()})")
        r = run("wait", ESSGRAPH_WAIT_TIMEOUT_S="0")
        c.ok(r.returncode == 0 and "server will build" in r.stderr,
             f"graphs.sh wait gives up (exit 0) when a graph is missing past the timeout: {r.stderr.strip()}")
        for i in (0, 1, 2):
            r = run("precompute", i)
            c.ok(r.returncode == 0, f"graphs.sh precompute, index {i}: exit {r.returncode}: {r.stderr.strip()[-800:]}")
        c.ok("nothing to do" in r.stderr, "graphs.sh precompute: an index past the datasets does nothing")
        r = run("wait", ESSGRAPH_WAIT_TIMEOUT_S="5")
        c.ok(r.returncode == 0 and "all 2 graphs are in the store" in r.stderr, f"graphs.sh wait: {r.stderr.strip()}")
        files = sorted(p.name for p in (store / "cache").glob("*.esg"))
        c.ok([f.split("-")[0] for f in files] == ["builtin", "walk40"], f"the store holds the two graphs: {files}")

        # The sharded precompute of walk40 (index 1) by graphs.sh distances / assemble, into a second store:
        # the graph file of the same name and content as the per-dataset precompute's.
        store2 = t / "store2"
        (store2 / "cache").mkdir(parents=True)
        sharded = dict(ESSGRAPH_CACHE_DIR=str(store2 / "cache"), ESSGRAPH_SHARD_DIR=str(store2 / "shards"),
                       ESSGRAPH_SHARD_DATASET="1", ESSGRAPH_SHARDS="3", ESSGRAPH_ASSEMBLE_WAIT_S="0")
        r = run("assemble", **sharded)
        c.ok(r.returncode != 0 and "shards" in r.stderr, f"graphs.sh assemble fails without shards: {r.stderr.strip()[-400:]}")
        for k in (2, 0, 1):
            r = run("distances", k, **sharded)
            c.ok(r.returncode == 0, f"graphs.sh distances, shard {k} of 3: {r.stderr.strip()[-600:]}")
        r = run("assemble", **sharded)
        c.ok(r.returncode == 0, f"graphs.sh assemble: {r.stderr.strip()[-600:]}")
        r = run("precompute", 1, ESSGRAPH_SHARDED_DATASET="1")
        c.ok(r.returncode == 0 and "sharded precompute" in r.stderr, f"graphs.sh precompute skips the sharded dataset: {r.stderr.strip()}")
        one = sorted((store / "cache").glob("walk40-*.esg"))
        two = sorted((store2 / "cache").glob("walk40-*.esg"))
        if c.ok(len(one) == 1 and len(two) == 1 and one[0].name == two[0].name,
                f"the sharded precompute writes the graph file the server looks for: {[p.name for p in one + two]}"):
            def content(f: Path) -> str:
                out = subprocess.run([args.essgraph, "graph", "info", str(f), "--json"], capture_output=True, text=True)
                return json.loads(out.stdout)["content_hash"] if out.returncode == 0 else out.stderr
            c.ok(content(one[0]) == content(two[0]), "the sharded graph is the per-dataset precompute's (content hash)")

        # The server must load both from the store and build nothing.
        log = t / "server.log"
        with open(log, "w") as lf:
            proc = subprocess.Popen([args.server, "--listen", "127.0.0.1:0", "--cache-dir", str(store / "cache"),
                                     "--datasets", str(etc / "datasets.json"), "--shutdown-grace", "2"],
                                    stdout=lf, stderr=subprocess.STDOUT)
        try:
            port, serving, deadline = None, False, time.time() + 120
            while time.time() < deadline and proc.poll() is None:
                text = log.read_text()
                m = re.search(r"\(port (\d+)\)", text)
                if m:
                    port = m.group(1)
                    h = subprocess.run([args.client, "--server", f"127.0.0.1:{port}", "health", "--deadline-s", "2"],
                                       capture_output=True, text=True)
                    if h.returncode == 0:
                        serving = True
                        break
                time.sleep(0.2)
            text = log.read_text()
            c.ok(serving, f"essgraph-server on the store reaches SERVING: {text[-1500:]}")
            for name in ("builtin", "walk40"):
                c.ok(f"dataset {name}: graph loaded from cache" in text, f"the server loads {name}'s graph from the store")
            c.ok("building the essential graph" not in text and "rebuilding" not in text,
                 "the server builds no graph the Job precomputed")
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
                try:
                    rc = proc.wait(timeout=15)
                    c.ok(rc == 0, f"essgraph-server exits 0 on SIGTERM (exit {rc})")
                except subprocess.TimeoutExpired:
                    proc.kill()
                    c.fail("essgraph-server did not stop within 15 s of SIGTERM")
        c.ok("health NOT_SERVING" in log.read_text(), "the server goes NOT_SERVING on SIGTERM")
    return 0


# ---- main --------------------------------------------------------------------------------------------

def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("part", choices=["static", "render", "graph-store"])
    ap.add_argument("--repo", default=str(Path(__file__).resolve().parents[2]))
    ap.add_argument("--build-dir", help="build tree: essgraph-load is looked for there for the ldd check")
    ap.add_argument("--binary", action="append", default=[], help="a built binary of the image (ldd check)")
    ap.add_argument("--essgraph")
    ap.add_argument("--server")
    ap.add_argument("--client")
    ap.add_argument("--seed-graph", help="a graph of builtin with default parameters (the ctest fixture's)")
    args = ap.parse_args()
    repo = Path(args.repo).resolve()
    c = Checker()
    rc = 0
    if args.part == "static":
        binaries = [Path(b) for b in args.binary]
        if args.build_dir:
            binaries += [p for p in Path(args.build_dir).rglob("essgraph-load") if p.is_file() and os.access(p, os.X_OK)]
        static_part(repo, binaries, c)
    elif args.part == "render":
        rc = render_part(repo, c)
    else:
        rc = graph_store_part(repo, args, c)
    print(f"{args.part}: {c.passed} checks passed, {len(c.failures)} failed")
    if c.failures:
        return 1
    return rc


if __name__ == "__main__":
    sys.exit(main())

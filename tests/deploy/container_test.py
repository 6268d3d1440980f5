#!/usr/bin/env python3
"""The image run as a container (ctest `container_run`, labels long + deploy).

Builds localhost/essgraph:0.1.0 with scripts/image.sh when it is missing, then runs it with podman as
docs/deploy.md describes, and checks from the host:

  1. the container starts with the image's default command, ports published with `-p` on loopback;
  2. its HEALTHCHECK turns healthy. podman runs health checks on a timer only through systemd, which
     these machines do not have, so the wait loop runs `podman healthcheck run` itself (the image's
     check, with its own command) and reads `{{.State.Health.Status}}`;
  3. `essgraph-client synth` (the host's build) through the published gRPC port streams a clip: every
     frame written as OBJ, report.json agreeing;
  4. the metrics port (9464, published) shows that request:
     essgraph_requests_total{code="OK",method="Synthesize"} >= 1;
  5. SIGTERM drains: while two slow readers (essgraph-load, 30 fps) are mid-stream, `podman kill
     --signal TERM`; health goes NOT_SERVING, a new stream is refused with UNAVAILABLE, both streams in
     flight finish with every frame, the log says "shutting down: ... 2 streams in flight get 25.0 s"
     and "stopped", the container exits 0 within the grace period.

Exit 77 (skipped) when podman cannot be installed or cannot run a container here; 1 on any failure.
The container and its anonymous volume are removed however the test ends.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

SKIP = 77
IMAGE = "localhost/essgraph:0.1.0"
LABEL = "essgraph.test=container_run"
GRACE_S = 25.0  # the image's --shutdown-grace (docker/Dockerfile CMD)


class Failed(Exception):
    pass


def log(msg: str) -> None:
    print(f"container_test: {msg}", flush=True)


def check(cond: bool, what: str, detail: str = "") -> None:
    """Passes quietly with `what`; a failure says `what` and then `detail` (output, logs)."""
    if not cond:
        raise Failed(f"{what}: {detail}" if detail else what)
    log(f"ok: {what}")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Podman:
    def __init__(self, conf: str) -> None:
        self.env = dict(os.environ, CONTAINERS_CONF=conf)

    def run(self, *args: str, timeout: float = 120, check_rc: bool = False) -> subprocess.CompletedProcess:
        r = subprocess.run(["podman", "--runtime", "/usr/sbin/runc", *args], env=self.env, capture_output=True,
                           text=True, timeout=timeout)
        if check_rc and r.returncode != 0:
            raise Failed(f"podman {' '.join(args)}: exit {r.returncode}: {r.stderr.strip()}")
        return r

    def inspect(self, name: str, fmt: str) -> str:
        return self.run("inspect", "--format", fmt, name).stdout.strip()

    def logs(self, name: str) -> str:
        r = self.run("logs", name)
        return r.stdout + r.stderr


def metrics(port: int) -> dict[tuple[str, frozenset], float]:
    """Prometheus text format: {(name, labels): value}."""
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics", timeout=5) as r:
        text = r.read().decode()
    out = {}
    for line in text.splitlines():
        m = re.match(r"^([a-zA-Z_:][a-zA-Z0-9_:]*)(?:\{(.*)\})?\s+(\S+)$", line)
        if m and not line.startswith("#"):
            labels = frozenset(re.findall(r'(\w+)="((?:[^"\\]|\\.)*)"', m.group(2) or ""))
            out[(m.group(1), labels)] = float(m.group(3))
    return out


def metric(ms: dict, name: str, **labels: str) -> float | None:
    return ms.get((name, frozenset(labels.items())))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repo", default=str(Path(__file__).resolve().parents[2]))
    ap.add_argument("--build-dir", required=True, help="build tree: scripts/image.sh writes its files under image/")
    ap.add_argument("--client", required=True, help="the host's essgraph-client")
    ap.add_argument("--load", required=True, help="the host's essgraph-load")
    ap.add_argument("--image", default=IMAGE)
    ap.add_argument("--healthy-timeout", type=float, default=600,
                    help="seconds to wait for healthy (the first start builds the graph of builtin)")
    args = ap.parse_args()
    repo = Path(args.repo).resolve()
    env = dict(os.environ, BUILD_DIR=str(Path(args.build_dir).resolve()))

    # The image (built when missing: tens of minutes), and whether podman runs here at all.
    log(f"scripts/image.sh --if-missing ({args.image})")
    t = time.monotonic()
    r = subprocess.run([str(repo / "scripts" / "image.sh"), "--if-missing"], env=env)
    if r.returncode == SKIP:
        print("SKIP: podman cannot be installed or cannot run a container here (scripts/image.sh said why above)")
        return SKIP
    if r.returncode != 0:
        print(f"FAIL: scripts/image.sh exited {r.returncode}")
        return 1
    log(f"image ready after {time.monotonic() - t:.0f} s")
    conf = subprocess.run([str(repo / "scripts" / "image.sh"), "--conf"], env=env, capture_output=True,
                          text=True, check=True).stdout.strip()
    pm = Podman(conf)
    probe = pm.run("run", "--rm", "--network=none", "--entrypoint", "true", args.image)
    if probe.returncode != 0:
        print(f"SKIP: podman cannot run a container here: {probe.stderr.strip()}")
        return SKIP

    # Containers left by a run that was killed (SIGKILL, say) are removed; a live run's are left alone.
    r = pm.run("ps", "--all", "--filter", f"label={LABEL}", "--format", "{{.Names}}")
    for old in r.stdout.split():
        pid = old.rpartition("-")[2]
        if not (pid.isdigit() and Path(f"/proc/{pid}").exists()):
            log(f"removing {old}, left by an earlier run")
            pm.run("rm", "--force", "--volumes", "--time", "0", old)

    def on_signal(signum: int, _frame: object) -> None:
        raise Failed(f"stopped by signal {signum}")
    signal.signal(signal.SIGTERM, on_signal)  # ctest's timeout, a kill: the container is still removed
    signal.signal(signal.SIGINT, on_signal)

    name = f"essgraph-ctest-{os.getpid()}"
    load_proc: subprocess.Popen | None = None
    tmp = Path(tempfile.mkdtemp(prefix="essgraph-container-"))
    try:
        grpc_port, metrics_port = free_port(), free_port()
        server = f"127.0.0.1:{grpc_port}"
        # The image's own default command (listen 0.0.0.0:50051, metrics 0.0.0.0:9464, grace 25 s),
        # published on loopback. Sized as one replica of the compose file / the Kubernetes base.
        run = ["run", "-d", "--name", name, "--label", LABEL, "-p", f"127.0.0.1:{grpc_port}:50051",
               "-p", f"127.0.0.1:{metrics_port}:9464", "--cpus", "2", "--memory", "512m", args.image]
        t_start = time.monotonic()
        r = pm.run(*run)
        check(r.returncode == 0, f"podman {' '.join(run)}", f"exit {r.returncode}: {r.stderr.strip()}")
        log(f"container {name}: gRPC on {server}, metrics on 127.0.0.1:{metrics_port}")

        # HEALTHCHECK: starting -> healthy. No systemd here, so no health timer: run the check ourselves.
        status, deadline = "", time.monotonic() + args.healthy_timeout
        while time.monotonic() < deadline:
            if pm.inspect(name, "{{.State.Status}}") != "running":
                raise Failed(f"the container stopped before it was healthy: {pm.logs(name)[-3000:]}")
            pm.run("healthcheck", "run", name, timeout=30)
            status = pm.inspect(name, "{{.State.Health.Status}}")
            if status == "healthy":
                break
            time.sleep(2)
        t_healthy = time.monotonic() - t_start
        check(status == "healthy", f"the HEALTHCHECK turns healthy (status {status!r} after {t_healthy:.0f} s)",
              pm.logs(name)[-3000:])
        log(f"healthy {t_healthy:.1f} s after podman run (the graph of builtin built inside the container)")

        # A clip through the published port, with the host's client.
        clip = tmp / "clip"
        path = repo / "docs" / "examples" / "walk_then_run.json"
        r = subprocess.run([args.client, "--server", server, "synth", "--dataset", "builtin", "--path", str(path),
                            "--out", str(clip)], capture_output=True, text=True, timeout=120)
        check(r.returncode == 0, f"essgraph-client synth through the published port {server}",
              f"exit {r.returncode}: {r.stderr.strip()}")
        objs = sorted(clip.glob("frame_*.obj"))
        report = json.loads((clip / "report.json").read_text())
        check(len(objs) > 0 and report.get("frames_received") == report.get("frame_count") == len(objs),
              f"the clip's frames are written: {len(objs)} OBJ files, report frames_received "
              f"{report.get('frames_received')} of frame_count {report.get('frame_count')}")
        check(all(o.stat().st_size > 0 for o in objs), "every frame file has content")
        frames_per_clip = len(objs)

        # The metrics endpoint counts it.
        ms = metrics(metrics_port)
        ok_synth = metric(ms, "essgraph_requests_total", code="OK", method="Synthesize")
        check(ok_synth is not None and ok_synth >= 1,
              f'essgraph_requests_total{{code="OK",method="Synthesize"}} = {ok_synth} (>= 1) at 127.0.0.1:{metrics_port}')

        # SIGTERM with two slow readers mid-stream (30 fps: each stream takes frames / 30 s).
        load_out = tmp / "load.json"
        with open(load_out, "w") as lf, open(tmp / "load.err", "w") as le:
            load_proc = subprocess.Popen(
                [args.load, "--server", server, "--dataset", "builtin", "--path", str(path), "--concurrency", "2",
                 "--connections", "1", "--requests", "2", "--burst", "--slow-readers", "2", "--slow-fps", "30",
                 "--window-kb", "64", "--json"], stdout=lf, stderr=le)
        deadline, open_streams = time.monotonic() + 20, 0.0
        while time.monotonic() < deadline and load_proc.poll() is None:
            open_streams = metric(metrics(metrics_port), "essgraph_streams_open") or 0.0
            if open_streams >= 2:
                break
            time.sleep(0.1)
        check(open_streams >= 2, f"two streams are open before SIGTERM (essgraph_streams_open = {open_streams})")
        time.sleep(1.0)  # well inside the streams (about 30 frames of 195 read)
        t_term = time.monotonic()
        pm.run("kill", "--signal", "TERM", name, check_rc=True)
        time.sleep(0.5)
        h = subprocess.run([args.client, "--server", server, "health", "--deadline-s", "3"], capture_output=True,
                           text=True, timeout=30)
        check(h.returncode != 0 and "NOT_SERVING" in h.stdout + h.stderr, "health is NOT_SERVING while draining",
              f"exit {h.returncode}: {h.stdout.strip()} {h.stderr.strip()}")
        n = subprocess.run([args.client, "--server", server, "synth", "--dataset", "builtin", "--path", str(path),
                            "--out", str(tmp / "refused")], capture_output=True, text=True, timeout=60)
        check(n.returncode != 0 and "UNAVAILABLE" in n.stderr, "a new stream while draining is refused with UNAVAILABLE",
              f"exit {n.returncode}: {n.stderr.strip()}")
        w = pm.run("wait", name, timeout=GRACE_S + 30)
        t_exit = time.monotonic() - t_term
        exit_code = pm.inspect(name, "{{.State.ExitCode}}")
        check(w.returncode == 0 and exit_code == "0", f"the container exits 0 after SIGTERM (exit {exit_code})",
              f"podman wait: {w.stdout.strip()} {w.stderr.strip()}")
        check(t_exit < GRACE_S + 2, f"it stops within the grace period: {t_exit:.1f} s after SIGTERM "
                                    f"(grace {GRACE_S:.0f} s, then 1 s to stop, 1 s margin)")
        rc = load_proc.wait(timeout=60)
        rep = json.loads(load_out.read_text())
        check(rc == 0 and rep.get("ok") == 2 and rep.get("failed_total") == 0 and rep.get("interrupted") == 0
              and rep.get("frames") == 2 * frames_per_clip,
              f"both streams in flight finish with every frame: essgraph-load exit {rc}, ok {rep.get('ok')}, "
              f"failed {rep.get('failed')}, interrupted {rep.get('interrupted')}, frames {rep.get('frames')} of "
              f"{2 * frames_per_clip}", (tmp / "load.err").read_text()[-1500:])
        text = pm.logs(name)
        check(re.search(r"shutting down: health NOT_SERVING, new streams refused, 2 streams in flight get 25\.0 s",
                        text) is not None, "the log shows the drain with 2 streams in flight", text[-2000:])
        lines = [line for line in text.splitlines() if line.strip()]
        check(bool(lines) and lines[-1].endswith("] stopped"), 'the log ends with "stopped"', text[-2000:])
        log(f"SIGTERM to exit {t_exit:.1f} s with 2 streams in flight (each {frames_per_clip} frames at 30 fps)")
        print(f"container_run: healthy after {t_healthy:.1f} s, clip of {frames_per_clip} frames, drain {t_exit:.1f} s")
        return 0
    except (Failed, subprocess.TimeoutExpired, OSError, ValueError) as e:
        print(f"FAIL: {e}")
        print("---- container log (tail) ----\n" + pm.logs(name)[-4000:])
        return 1
    finally:
        if load_proc is not None and load_proc.poll() is None:
            load_proc.kill()
            load_proc.wait()
        pm.run("rm", "--force", "--volumes", "--time", "0", name)
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Summarise the essgraph-load JSON reports of scripts/load_test.sh: Markdown tables on stdout and an
SVG plot of throughput and p99 time to first frame against concurrency (standard library only).

    scripts/load_report.py OUT_DIR [--svg PLOT.svg]
"""
import argparse
import json
import math
import os
import sys

SWEEP_C = [1, 4, 16, 64, 128]


def load(out, name):
    path = os.path.join(out, name + ".json")
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f)


def pct(cpu_s, dur):
    return "-" if cpu_s is None or not dur else f"{100 * cpu_s / dur:.0f}%"


def failed(r):
    f = r.get("failed") or {}
    return ", ".join(f"{k} {v}" for k, v in sorted(f.items())) or "0"


def mb(b):
    return "-" if b is None else f"{b / 1e6:.1f}"


def row(cells):
    return "| " + " | ".join(str(c) for c in cells) + " |"


def sweep_table(out, prefix, paced):
    lines = []
    if paced:
        head = ["C", "streams ok", "failed", "demand fps", "frames/s", "per-stream fps p10 / min",
                "TTFF ms p50 / p90 / p99 / max", "plan search ms p99 / max", "gap ms p99 / max", "server CPU",
                "generator CPU (us/frame)", "other CPU"]
    else:
        head = ["C", "K", "streams ok", "failed", "streams/s", "frames/s", "MB/s", "TTFF ms p50 / p90 / p99 / max",
                "plan search ms p99 / max", "gap ms p99 / max", "server CPU", "generator CPU (us/frame)", "other CPU"]
    lines.append(row(head))
    lines.append(row(["---"] * len(head)))
    names = [(c, f"{prefix}-c{c}") for c in SWEEP_C]
    if paced:
        names.append(("64, plan budget 1000 ms (the old default)", f"{prefix}-c64-budget1000"))
        names.append(("64, 64 KiB window", f"{prefix}-c64-w64"))
    for c, name in names:
        r = load(out, name)
        if r is None:
            continue
        d = r["duration_s"]
        t, g = r["ttff_ms"], r["gap_ms"]
        ttff = f"{t['p50']:.0f} / {t['p90']:.0f} / {t['p99']:.0f} / {t['max']:.0f}"
        gap = f"{g['p99']:.1f} / {g['max']:.0f}"
        ps = r.get("plan_search_ms")
        plan = f"{ps['p99']:.0f} / {ps['max']:.0f}" if ps and ps.get("count") else "-"
        gen = f"{pct(r['client_cpu_s'], d)} ({r['client_cpu_per_frame_us']:.0f})"
        if paced:
            fps = r["stream_fps"]
            lines.append(row([c, r["ok"], failed(r), 30 * r["concurrency"], f"{r['frames_per_s']:.0f}",
                              f"{fps.get('p10', 0):.1f} / {fps.get('min', 0):.1f}", ttff, plan, gap,
                              pct(r.get("server_cpu_s"), d), gen, pct(r.get("other_cpu_s"), d)]))
        else:
            lines.append(row([c, r["connections"], r["ok"], failed(r), f"{r['requests_per_s']:.1f}",
                              f"{r['frames_per_s']:.0f}", f"{r['mb_per_s']:.1f}", ttff, plan, gap,
                              pct(r.get("server_cpu_s"), d), gen, pct(r.get("other_cpu_s"), d)]))
    return lines


def group(r, name):
    return (r.get("groups") or {}).get(name) or {}


def slow_table(out):
    base, mixed, small = load(out, "slow-baseline"), load(out, "slow"), load(out, "slow-w64")
    if not base or not mixed:
        return []
    head = ["run", "normal clients' frames/s", "normal per-stream fps p50 / p10", "normal TTFF ms p50 / p99",
            "slow readers' frames/s (demand)", "slow gap ms p99 / max", "ok / failed / cut at end",
            "server RSS MB start / max / end"]
    lines = [row(head), row(["---"] * len(head))]
    runs = [("20 normal alone", base), ("200 slow (5 fps) + 20 normal", mixed)]
    if small:
        runs.append(("the same, 64 KiB window", small))
    for label, r in runs:
        n = group(r, "normal") or r
        s = group(r, "slow")
        nf = n.get("stream_fps", {})
        slow_fps = f"{s['frames_per_s']:.0f} ({5 * r['options']['slow_readers']})" if s else "-"
        slow_gap = f"{s['gap_ms']['p99']:.0f} / {s['gap_ms']['max']:.0f}" if s else "-"
        lines.append(row([label, f"{n['frames_per_s']:.0f}", f"{nf.get('p50', 0):.0f} / {nf.get('p10', 0):.0f}",
                          f"{n['ttff_ms']['p50']:.0f} / {n['ttff_ms']['p99']:.0f}", slow_fps, slow_gap,
                          f"{r['ok']} / {failed(r)} / {r['interrupted']}",
                          f"{mb(r['rss_start_bytes'])} / {mb(r['rss_max_bytes'])} / {mb(r['rss_end_bytes'])}"]))
    return lines


def rss_at(r, t_s):
    """RSS of the first timeline sample at or after t_s."""
    for s in r.get("timeline", []):
        if s["t_s"] >= t_s and s.get("rss_bytes"):
            return s["rss_bytes"]
    return None


def kv_table(pairs):
    lines = [row(["", ""]), row(["---", "---"])]
    lines += [row([k, v]) for k, v in pairs]
    return lines


def cancel_table(out):
    r = load(out, "cancel")
    if not r:
        return []
    return kv_table([
        ("streams started / cancelled on purpose / ok / failed",
         f"{r['started']} / {r['cancelled']} / {r['ok']} / {failed(r)}"),
        ("frames received, run time", f"{r['frames']}, {r['duration_s']:.0f} s ({r['requests_per_s']:.0f} streams/s)"),
        ("server open streams start -> end", f"{r['open_streams_start']} -> {r['open_streams_end']}"),
        ("server RSS MB start / max / end", f"{mb(r['rss_start_bytes'])} / {mb(r['rss_max_bytes'])} / {mb(r['rss_end_bytes'])}"
                                            f" ({100 * (r['rss_growth'] or 0):+.2f} %)"),
    ])


def soak_table(out):
    r = load(out, "soak")
    if not r:
        return []
    warm = rss_at(r, 30)
    end = r["rss_end_bytes"]
    growth_warm = (end - warm) / warm if warm and end else None
    tl = r.get("timeline", [])
    rss = [s["rss_bytes"] for s in tl if s.get("rss_bytes")]
    return kv_table([
        ("target / achieved stream rate", f"{r['options']['rate']:.2f} / {r['requests_per_s']:.2f} streams/s"),
        ("streams ok / failed / cut at end", f"{r['ok']} / {failed(r)} / {r['interrupted']}"),
        ("frames/s, MB/s", f"{r['frames_per_s']:.0f}, {r['mb_per_s']:.1f}"),
        ("TTFF ms p50 / p99 / max", f"{r['ttff_ms']['p50']:.0f} / {r['ttff_ms']['p99']:.0f} / {r['ttff_ms']['max']:.0f}"),
        ("gap ms p99 / max", f"{r['gap_ms']['p99']:.1f} / {r['gap_ms']['max']:.0f}"),
        ("server CPU / generator CPU / other", f"{pct(r.get('server_cpu_s'), r['duration_s'])} / "
                                                f"{pct(r['client_cpu_s'], r['duration_s'])} / {pct(r.get('other_cpu_s'), r['duration_s'])}"),
        ("server RSS MB start / at 30 s / min / max / end",
         f"{mb(r['rss_start_bytes'])} / {mb(warm)} / {mb(min(rss) if rss else None)} / {mb(r['rss_max_bytes'])} / {mb(end)}"),
        ("RSS growth start -> end / 30 s -> end",
         f"{100 * (r['rss_growth'] or 0):+.2f} % / " + ("-" if growth_warm is None else f"{100 * growth_warm:+.2f} %")),
        ("open streams start -> end", f"{r['open_streams_start']} -> {r['open_streams_end']}"),
    ])


def admission_table(out, name="admission"):
    r = load(out, name)
    if not r:
        return []
    fm = r.get("fail_ms", {})
    fps = r.get("stream_fps", {})
    return kv_table([
        ("streams ok / failed by code / cut at end", f"{r['ok']} / {failed(r)} / {r['interrupted']}"),
        ("rejection returned after, ms p50 / p99 / max",
         f"{fm.get('p50', 0):.1f} / {fm.get('p99', 0):.1f} / {fm.get('max', 0):.1f}"),
        ("admitted streams: TTFF ms p50 / p99 / max",
         f"{r['ttff_ms']['p50']:.0f} / {r['ttff_ms']['p99']:.0f} / {r['ttff_ms']['max']:.0f}"),
        ("admitted streams: gap ms p99 / max, per-stream fps p10",
         f"{r['gap_ms']['p99']:.1f} / {r['gap_ms']['max']:.0f}, {fps.get('p10', 0):.1f}"),
        ("frames/s (64 x 30 = 1920 demanded by the admitted)", f"{r['frames_per_s']:.0f}"),
        ("server open streams max sampled / end",
         f"{max([s['open_streams'] or 0 for s in r.get('timeline', [])] or [0])} / {r['open_streams_end']}"),
        ("server RSS MB start / end", f"{mb(r['rss_start_bytes'])} / {mb(r['rss_end_bytes'])}"),
    ])


# ---------------------------------------------------------------------------------------------------
# SVG

def svg_plot(out, path):
    series = []
    for prefix, label, colour in (("sweep", "full-speed readers", "#1f77b4"), ("fps30", "30-fps readers", "#d62728"),
                                  ("hot", "full speed, identical requests (cached)", "#2ca02c")):
        pts = []
        for c in SWEEP_C:
            r = load(out, f"{prefix}-c{c}")
            if r:
                pts.append((c, r["frames_per_s"], r["ttff_ms"]["p99"]))
        if pts:
            series.append((label, colour, pts))
    if not series:
        return False
    W, H = 940, 380
    pw, ph = 340, 250
    panels = [(70, 50, "throughput (frames/s, log scale)", 1, True), (540, 50, "p99 time to first frame (ms, log scale)", 2, True)]
    xs = [math.log2(c) for c in SWEEP_C]
    x_lo, x_hi = min(xs), max(xs)
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" '
             f'font-family="sans-serif" font-size="12">',
             f'<rect width="{W}" height="{H}" fill="white"/>',
             f'<text x="{W / 2}" y="22" text-anchor="middle" font-size="15">essgraph-server on 2 cores: '
             f'throughput and p99 TTFF against concurrency (built-in character, path + poses, distinct requests)</text>']
    for (ox, oy, title, idx, logy) in panels:
        vals = [p[idx] for _, _, pts in series for p in pts]
        if logy:
            lo = 10 ** math.floor(math.log10(max(min(vals), 0.5)))
            hi = 10 ** math.ceil(math.log10(max(max(vals), 100) * 1.05))
            ty = lambda v: oy + ph - ph * (math.log10(max(v, lo)) - math.log10(lo)) / (math.log10(hi) - math.log10(lo))
            ticks = [10 ** k for k in range(int(math.log10(lo)), int(math.log10(hi)) + 1)]
        else:
            hi = max(vals) * 1.15
            step = 10 ** math.floor(math.log10(hi / 4))
            step *= 2 if hi / step > 10 else 1
            ty = lambda v: oy + ph - ph * v / hi
            ticks = [k * step for k in range(int(hi / step) + 1)]
        tx = lambda c: ox + pw * (math.log2(c) - x_lo) / (x_hi - x_lo)
        parts.append(f'<text x="{ox + pw / 2}" y="{oy - 10}" text-anchor="middle" font-size="13">{title}</text>')
        parts.append(f'<rect x="{ox}" y="{oy}" width="{pw}" height="{ph}" fill="none" stroke="#444"/>')
        for t in ticks:
            y = ty(t)
            if oy - 0.5 <= y <= oy + ph + 0.5:
                parts.append(f'<line x1="{ox}" x2="{ox + pw}" y1="{y:.1f}" y2="{y:.1f}" stroke="#ddd"/>')
                parts.append(f'<text x="{ox - 6}" y="{y + 4:.1f}" text-anchor="end">{t:g}</text>')
        for c in SWEEP_C:
            x = tx(c)
            parts.append(f'<line x1="{x:.1f}" x2="{x:.1f}" y1="{oy + ph}" y2="{oy + ph + 5}" stroke="#444"/>')
            parts.append(f'<text x="{x:.1f}" y="{oy + ph + 18}" text-anchor="middle">{c}</text>')
        parts.append(f'<text x="{ox + pw / 2}" y="{oy + ph + 36}" text-anchor="middle">concurrent streams C</text>')
        if idx == 1:  # the demand of 30-fps readers
            pts = " ".join(f"{tx(c):.1f},{ty(30 * c):.1f}" for c in SWEEP_C if 30 * c <= hi)
            parts.append(f'<polyline points="{pts}" fill="none" stroke="#999" stroke-dasharray="5,4"/>')
            parts.append(f'<text x="{tx(4) + 4:.1f}" y="{ty(120) - 6:.1f}" fill="#777">demand of C x 30 fps</text>')
        else:  # the goal
            y = ty(100)
            parts.append(f'<line x1="{ox}" x2="{ox + pw}" y1="{y:.1f}" y2="{y:.1f}" stroke="#999" stroke-dasharray="5,4"/>')
            parts.append(f'<text x="{ox + 6}" y="{y - 5:.1f}" fill="#777">goal: 100 ms</text>')
        extra = load(out, "fps30-c64-budget1000")
        if extra:  # one more point: the 30-fps case at C = 64 with the old 1000 ms plan budget
            v = extra["frames_per_s"] if idx == 1 else extra["ttff_ms"]["p99"]
            parts.append(f'<circle cx="{tx(64):.1f}" cy="{ty(v):.1f}" r="5" fill="none" stroke="#d62728" stroke-width="2"/>')
            if idx == 2:
                parts.append(f'<text x="{tx(64) - 8:.1f}" y="{ty(v) + 18:.1f}" text-anchor="end" fill="#d62728">'
                             f'30 fps, 1000 ms plan budget</text>')
        for label, colour, pts in series:
            poly = " ".join(f"{tx(p[0]):.1f},{ty(p[idx]):.1f}" for p in pts)
            parts.append(f'<polyline points="{poly}" fill="none" stroke="{colour}" stroke-width="2"/>')
            for p in pts:
                parts.append(f'<circle cx="{tx(p[0]):.1f}" cy="{ty(p[idx]):.1f}" r="3.5" fill="{colour}"/>')
    lx = 70
    for label, colour, _ in series:
        parts.append(f'<rect x="{lx}" y="{H - 22}" width="14" height="4" fill="{colour}"/>')
        parts.append(f'<text x="{lx + 20}" y="{H - 16}">{label}</text>')
        lx += 40 + 7 * len(label)
    parts.append("</svg>")
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as f:
        f.write("\n".join(parts) + "\n")
    return True


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("out")
    ap.add_argument("--svg")
    a = ap.parse_args()
    sections = [
        ("Concurrency sweep, full-speed readers", sweep_table(a.out, "sweep", False)),
        ("Concurrency sweep, full-speed readers, identical requests (plan and frame caches hot)", sweep_table(a.out, "hot", False)),
        ("Concurrency sweep, every stream read at 30 fps", sweep_table(a.out, "fps30", True)),
        ("200 slow readers + 20 normal clients", slow_table(a.out)),
        ("10,000 streams cancelled at random points", cancel_table(a.out)),
        ("Soak at 70 % of capacity", soak_table(a.out)),
        ("Over the admission cap (64): 128 streams at 30 fps, ramped", admission_table(a.out)),
        ("The same with a 64 KiB window", admission_table(a.out, "admission-w64")),
    ]
    for title, lines in sections:
        if len(lines) > 2:
            print(f"### {title}\n")
            print("\n".join(lines))
            print()
    if a.svg and svg_plot(a.out, a.svg):
        print(f"plot: {a.svg}", file=sys.stderr)


if __name__ == "__main__":
    main()

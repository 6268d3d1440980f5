#!/usr/bin/env bash
# Full-scale load runs of essgraph-server with essgraph-load (issue 6); the figures are in BENCHMARKS.md
# ("Service under load"). Loopback only: the server and the generator share the machine's cores.
#
#   scripts/load_test.sh                 # every run, about 12 minutes on 2 cores
#   BUILD=/work/build-load OUT=out/load scripts/load_test.sh
#   SCALE=0.1 scripts/load_test.sh       # dry run: every duration and request count x 0.1
#   ONLY="sweep soak" scripts/load_test.sh
#
# Every request is made distinct (--vary: paths turned and scaled at random, pose times scaled), so the
# server plans each one as it would for a game backend's players; sweephot repeats the two requests
# verbatim (the server's plan and frame caches then answer everything: the transport's ceiling).
# Measured windows follow a warm-up (--warmup: the initial burst of C plans is not counted) except in
# the soak, cancel and admission runs, which are about the whole run. budget: the 64 x 30 fps case with
# the old default plan search budget (1000 ms; the server's default is now 50 ms).
# Runs (ONLY picks a subset): sweep (full-speed readers, C = 1 4 16 64 128), sweephot (the same with
# identical requests), sweep30 (every stream read at 30 fps), slow (200 readers at 5 fps + 20 normal clients, and the 20 alone),
# cancel (10,000 streams cancelled at random points), soak (3 minutes at 70 % of the sweep's capacity),
# admission (128 streams at 30 fps ramped over 10 s against the default cap of 64),
# burst (64 distinct 15 m S-curve paths started at once on a fresh server, read at 30 fps: whole plans,
# live, live with --reuse-topology; three seeds each), steady (the same paths ramped over 10 s, whole
# and live), steer (64 live Drive streams at 30 fps steered every 2 s), cap (a closed-loop client at
# exactly the default cap of 64 for 60 s).
# Each run writes OUT/NAME.json (essgraph-load --json), OUT/NAME.txt (its table) and OUT/NAME.cmd; then
# scripts/load_report.py writes OUT/summary.md and the plot (PLOT, default docs/bench/load_concurrency.svg).
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${BUILD:-$ROOT/build}
OUT=${OUT:-$ROOT/out/load}
CACHE=${CACHE:-/tmp/loadcache}
PORT=${PORT:-50090}
SCALE=${SCALE:-1}
ONLY=${ONLY:-sweep sweephot sweep30 budget slow window cancel soak admission burst steady steer cap}
PLOT=${PLOT:-$ROOT/docs/bench/load_concurrency.svg}

SERVER_BIN=$BUILD/server/essgraph-server
LOAD_BIN=$BUILD/client/essgraph-load
CLIENT_BIN=$BUILD/client/essgraph-client
for b in "$SERVER_BIN" "$LOAD_BIN" "$CLIENT_BIN"; do
  [[ -x $b ]] || { echo "missing $b: ninja -C $BUILD essgraph-server essgraph-load essgraph-client" >&2; exit 2; }
done
command -v jq >/dev/null || { echo "needs jq" >&2; exit 2; }
EX=$ROOT/docs/examples
# Both constraint kinds of the built-in character, 50/50: a 214-frame walk-then-run path (plan search
# ~70-130 ms) and a 133-frame pose sequence (plan ~3 ms).
HOT=(--path "$EX/walk_then_run.json" --poses "$EX/poses.json")
MIX=("${HOT[@]}" --vary)
mkdir -p "$OUT" "$CACHE"

SERVER_PID=
want() { [[ " $ONLY " == *" $1 "* ]]; }
scaled() { awk -v x="$1" -v s="$SCALE" 'BEGIN { v = x * s; if (v < 1) v = 1; printf "%d", v }'; }
conns() { (( $1 < 8 )) && echo "$1" || echo 8; }

start_server() {  # NAME [server flags...]
  local name=$1; shift
  "$SERVER_BIN" --listen "127.0.0.1:$PORT" --cache-dir "$CACHE" "$@" >"$OUT/server-$name.log" 2>&1 &
  SERVER_PID=$!
  for _ in $(seq 600); do  # the first start builds the built-in graph (~15 s), later ones load it
    if "$CLIENT_BIN" --server "127.0.0.1:$PORT" health --deadline-s 2 >/dev/null 2>&1; then
      echo "server $name: pid $SERVER_PID, port $PORT, $*"
      return 0
    fi
    kill -0 "$SERVER_PID" 2>/dev/null || { echo "server $name died; see $OUT/server-$name.log" >&2; exit 1; }
    sleep 0.5
  done
  echo "server $name not SERVING after 5 minutes" >&2
  exit 1
}

stop_server() {
  [[ -n $SERVER_PID ]] || return 0
  kill -TERM "$SERVER_PID" 2>/dev/null || true
  wait "$SERVER_PID" || echo "server exited with $?" >&2
  SERVER_PID=
}
trap stop_server EXIT

load() {  # NAME [essgraph-load flags...]
  local name=$1; shift
  echo "essgraph-load --server 127.0.0.1:$PORT --server-pid \$SERVER_PID --json $*" >"$OUT/$name.cmd"
  "$LOAD_BIN" --server "127.0.0.1:$PORT" --server-pid "$SERVER_PID" --json "$@" >"$OUT/$name.json" 2>"$OUT/$name.txt"
  jq -r --arg n "$name" '"\($n): ok \(.ok) failed \(.failed | tostring) cancelled \(.cancelled) frames/s \(.frames_per_s | floor) " +
      "TTFF p99 \(.ttff_ms.p99 | floor) ms, gap max \(.gap_ms.max | floor) ms, RSS \(.rss_start_bytes / 1e6 | floor) -> " +
      "\(.rss_end_bytes / 1e6 | floor) MB, open streams \(.open_streams_start) -> \(.open_streams_end)"' "$OUT/$name.json"
}

{
  echo "date: $(date -u +%FT%TZ)"
  echo "host: $(nproc) CPUs, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(free -g | awk '/Mem:/ {print $2}') GiB"
  echo "kernel: $(uname -r)"
  echo "git: $(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || echo '?') $(git -C "$ROOT" status --porcelain 2>/dev/null | wc -l) files changed"
  echo "server binary: $(sha256sum "$SERVER_BIN" | cut -c1-16), built $(date -u -r "$SERVER_BIN" +%FT%TZ)"
  echo "scale: $SCALE"
} | tee "$OUT/machine.txt"

if want sweep || want sweephot || want sweep30 || want budget || want slow || want window || want cancel || want soak; then
  # The sweeps need a cap above 128 streams; the default cap (64) is exercised by the admission run.
  start_server main --max-streams 256
  # Warm-up (not reported): fills the encoded-frame cache so every run starts from the same state.
  load warmup "${MIX[@]}" --concurrency 8 --connections 4 --duration "$(scaled 5)"

  if want sweep; then
    for c in 1 4 16 64 128; do
      load "sweep-c$c" "${MIX[@]}" --concurrency "$c" --connections "$(conns "$c")" --warmup "$(scaled 5)" --duration "$(scaled 20)"
    done
  fi
  if want sweephot; then
    for c in 1 4 16 64 128; do
      load "hot-c$c" "${HOT[@]}" --concurrency "$c" --connections "$(conns "$c")" --warmup "$(scaled 3)" --duration "$(scaled 10)"
    done
  fi
  if want sweep30; then
    for c in 1 4 16 64 128; do
      load "fps30-c$c" "${MIX[@]}" --concurrency "$c" --connections "$(conns "$c")" --slow-readers "$c" --slow-fps 30 \
        --warmup "$(scaled 5)" --duration "$(scaled 30)"
    done
  fi
  if want budget; then
    # The goal's case again with the old default plan search budget, 1000 ms (requests may ask for it).
    load fps30-c64-budget1000 "${MIX[@]}" --concurrency 64 --connections 8 --slow-readers 64 --slow-fps 30 --budget-ms 1000 \
      --warmup "$(scaled 5)" --duration "$(scaled 30)"
  fi
  if want slow; then
    load slow-baseline "${MIX[@]}" --concurrency 20 --connections 4 --warmup "$(scaled 5)" --duration "$(scaled 20)"
    load slow "${MIX[@]}" --concurrency 220 --connections 8 --slow-readers 200 --slow-fps 5 --warmup "$(scaled 10)" \
      --duration "$(scaled 60)"
  fi
  if want window; then
    # The same with a fixed 64 KiB HTTP/2 window per stream: by default gRPC's BDP probing grows the
    # window until a whole clip (2-3 MB) is buffered in the client, the server finishes the stream in
    # ~0.1 s and a slow reader holds nothing on the server; with 64 KiB it holds a stream open.
    load fps30-c64-w64 "${MIX[@]}" --concurrency 64 --connections 8 --slow-readers 64 --slow-fps 30 --window-kb 64 \
      --warmup "$(scaled 5)" --duration "$(scaled 30)"
    load slow-w64 "${MIX[@]}" --concurrency 220 --connections 8 --slow-readers 200 --slow-fps 5 --window-kb 64 \
      --warmup "$(scaled 10)" --duration "$(scaled 60)"
  fi
  if want cancel; then
    # Identical requests (plans cached): 10,000 plans of distinct requests would take ~4 minutes alone.
    load cancel "${HOT[@]}" --concurrency 64 --connections 8 --requests "$(scaled 10000)" --cancel-after 60 --cancel-random \
      --settle-s 10 --sample-interval 2
  fi
  if want soak; then
    # 70 % of capacity: capacity = the largest stream rate of the full-speed sweep (streams/s).
    cap=$(jq -s 'map(.requests_per_s) | max' "$OUT"/sweep-c*.json)
    rate=$(awk -v c="$cap" 'BEGIN { printf "%.2f", 0.7 * c }')
    echo "soak: capacity $cap streams/s, target $rate streams/s"
    load soak "${MIX[@]}" --concurrency 64 --connections 8 --rate "$rate" --duration "$(scaled 180)" --sample-interval 5
  fi
  stop_server
fi

if want admission; then
  start_server cap64  # the default cap: 64 concurrent streams
  load warmup-cap64 "${MIX[@]}" --concurrency 8 --connections 4 --duration "$(scaled 5)"  # as the main server's warm-up
  load admission "${MIX[@]}" --concurrency 128 --connections 8 --slow-readers 128 --slow-fps 30 --ramp "$(scaled 10)" \
    --duration "$(scaled 30)" --backoff-ms 200
  if want window; then
    load admission-w64 "${MIX[@]}" --concurrency 128 --connections 8 --slow-readers 128 --slow-fps 30 --ramp "$(scaled 10)" \
      --duration "$(scaled 30)" --backoff-ms 200 --window-kb 64
  fi
  stop_server
fi

# Live streams and steering (issue 14): the longer S-curve, distinct per request, every stream at 30 fps.
SCURVE=(--path "$EX/s_curve.json" --vary --concurrency 64 --slow-readers 64 --slow-fps 30)
if want burst; then
  for seed in 1 2 3; do  # each burst on a fresh server: no warm-up, caches cold (the graph from the cache dir)
    for mode in whole live topo; do
      flags=()
      [[ $mode != whole ]] && flags+=(--live)
      [[ $mode == topo ]] && flags+=(--reuse-topology)
      start_server "burst-$mode-$seed"
      load "burst-$mode-$seed" "${SCURVE[@]}" --burst --seed "$seed" "${flags[@]}"
      stop_server
    done
  done
fi
if want steady || want steer; then
  start_server live
  if want steady; then
    load steady-whole "${SCURVE[@]}" --ramp "$(scaled 10)" --warmup "$(scaled 12)" --duration "$(scaled 30)"
    load steady-live "${SCURVE[@]}" --live --ramp "$(scaled 10)" --warmup "$(scaled 12)" --duration "$(scaled 30)" --seed 7
  fi
  if want steer; then
    load steer "${SCURVE[@]}" --steer-every 2 --ramp "$(scaled 5)" --duration "$(scaled 30)" --seed 9
  fi
  stop_server
fi
if want cap; then
  start_server cap-exact  # the default cap, 64, and a closed-loop client holding exactly 64 streams
  load cap-exact --path "$EX/walk_then_run.json" --poses "$EX/poses.json" --vary --concurrency 64 --connections 8 \
    --duration "$(scaled 60)"
  stop_server
fi

python3 "$ROOT/scripts/load_report.py" "$OUT" --svg "$PLOT" >"$OUT/summary.md"
echo "wrote $OUT/summary.md and $PLOT"

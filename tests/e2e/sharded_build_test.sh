#!/usr/bin/env bash
# The sharded precompute as a Kubernetes Indexed Job runs it, with local processes: the built-in
# character's distances in 4 shards (JOB_COMPLETION_INDEX 0-3, all at once), one of them killed mid-shard
# (SIGKILL once it has said which rows it computes) and run again, the others run again (kept, not
# recomputed), then the assembled graph compared with the graph built in one process: the same content
# hash. Also: a damaged shard is DATA_LOSS at assembly and recomputed by its shard command.
#   sharded_build_test.sh ESSGRAPH WORKDIR
set -euo pipefail
essgraph="$1"
work="$2"
rm -rf "$work"
mkdir -p "$work"
shards="$work/shards"
fail() { echo "FAIL: $*" >&2; exit 1; }
hash_of() { "$essgraph" graph info "$1" --json | python3 -c 'import json, sys; print(json.load(sys.stdin)["content_hash"])'; }

# The reference: one process.
"$essgraph" graph build builtin --out "$work/single.esg" > "$work/single.log" 2>&1 || fail "single build: $(tail -3 "$work/single.log")"

# Four shards at once; shard 2 killed once it has started computing.
pids=()
for k in 0 1 3; do
  JOB_COMPLETION_INDEX=$k "$essgraph" graph distances builtin --shards 4 --out "$shards" > "$work/shard$k.log" 2>&1 &
  pids+=($!)
done
JOB_COMPLETION_INDEX=2 "$essgraph" graph distances builtin --shards 4 --out "$shards" > "$work/shard2.log" 2>&1 &
victim=$!
for _ in $(seq 1 3000); do
  grep -q "^shard 2 of 4" "$work/shard2.log" && break
  sleep 0.01
done
grep -q "^shard 2 of 4" "$work/shard2.log" || fail "shard 2 never started: $(cat "$work/shard2.log")"
kill -9 "$victim"
wait "$victim" && fail "shard 2 was not killed (it finished first)" || true
for p in "${pids[@]}"; do wait "$p" || fail "a shard failed: $(tail -3 "$work"/shard*.log)"; done
[ ! -e "$shards/distances-0002-of-0004.egs" ] || fail "the killed shard left a shard file"
for k in 0 1 3; do [ -s "$shards/distances-000$k-of-0004.egs" ] || fail "shard $k missing"; done

# Assembly refuses while shard 2 is missing, and says which.
if "$essgraph" graph build builtin --distances "$shards" --out "$work/sharded.esg" > "$work/early.log" 2>&1; then
  fail "assembled with a shard missing"
fi
grep -q "1 of 4 shards missing (2)" "$work/early.log" || fail "the missing shard is not named: $(cat "$work/early.log")"

# Rerun every shard as a Job would: shard 2 is computed, the others are kept.
for k in 0 1 2 3; do
  JOB_COMPLETION_INDEX=$k "$essgraph" graph distances builtin --shards 4 --out "$shards" > "$work/rerun$k.log" 2>&1 ||
    fail "rerun of shard $k: $(cat "$work/rerun$k.log")"
done
grep -q "^wrote .*distances-0002-of-0004.egs" "$work/rerun2.log" || fail "shard 2 not recomputed: $(cat "$work/rerun2.log")"
for k in 0 1 3; do grep -q "kept" "$work/rerun$k.log" || fail "shard $k recomputed: $(cat "$work/rerun$k.log")"; done

"$essgraph" graph build builtin --distances "$shards" --out "$work/sharded.esg" > "$work/sharded.log" 2>&1 ||
  fail "sharded build: $(tail -3 "$work/sharded.log")"
single=$(hash_of "$work/single.esg")
sharded=$(hash_of "$work/sharded.esg")
[ "$single" = "$sharded" ] || fail "sharded graph $sharded differs from the single build $single"
# Every figure of graph info but the timings.
untimed() {
  "$essgraph" graph info "$1" --json | python3 -c '
import json, sys
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k != "timings_s" and not k.endswith("seconds")}
    return [strip(x) for x in v] if isinstance(v, list) else v
print(json.dumps(strip(json.load(sys.stdin)), sort_keys=True))'
}
[ "$(untimed "$work/single.esg")" = "$(untimed "$work/sharded.esg")" ] || fail "graph info differs beyond the timings"

# A damaged shard: DATA_LOSS at assembly (named), recomputed by its shard command.
python3 - "$shards/distances-0001-of-0004.egs" <<'PY'
import sys
p = sys.argv[1]
b = bytearray(open(p, 'rb').read())
b[len(b) // 2] ^= 0x40
open(p, 'wb').write(bytes(b))
PY
if "$essgraph" graph build builtin --distances "$shards" --out "$work/damaged.esg" > "$work/damaged.log" 2>&1; then
  fail "assembled a damaged shard"
fi
grep -q "DATA_LOSS" "$work/damaged.log" && grep -q "distances-0001-of-0004.egs" "$work/damaged.log" ||
  fail "the damaged shard is not reported as DATA_LOSS by name: $(cat "$work/damaged.log")"
"$essgraph" graph distances builtin --shard 1/4 --out "$shards" > "$work/repair.log" 2>&1 || fail "repair: $(cat "$work/repair.log")"
grep -q "^wrote" "$work/repair.log" || fail "the damaged shard was kept: $(cat "$work/repair.log")"
"$essgraph" graph build builtin --distances "$shards" --out "$work/repaired.esg" > /dev/null 2>&1 || fail "build after repair"
[ "$(hash_of "$work/repaired.esg")" = "$single" ] || fail "repaired graph differs"
echo "sharded build: 4 shards, one killed and rerun, one damaged and recomputed; content hash $single both ways"

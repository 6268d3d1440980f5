#!/usr/bin/env bash
# The shared graph store of an essgraph deployment (docs/deploy.md, "Graph precomputation").
#
#   graphs.sh precompute   one index of the Indexed Job: builds the graph of dataset JOB_COMPLETION_INDEX
#                          into the store, exactly where essgraph-server looks for it
#   graphs.sh wait         init container of the serving replicas: waits until every dataset's graph is
#                          in the store (at most ESSGRAPH_WAIT_TIMEOUT_S; then the server builds it)
#   graphs.sh list         prints "index name spec graph-file" for every dataset
#   graphs.sh distances    one index of the sharded precompute's Indexed Job (deploy/components/
#                          sharded-precompute): shard JOB_COMPLETION_INDEX of ESSGRAPH_SHARDS of the pose
#                          distances of dataset ESSGRAPH_SHARD_DATASET, into SHARD_DIR/NAME
#   graphs.sh assemble     the step after it: waits for every shard, builds the graph from them into the
#                          store (where the server and `graphs.sh wait` look for it)
#
# Indices: 0 is the built-in character (essgraph-server always serves it), index i >= 1 is entry i-1
# of the datasets file, so the Job's completions are 1 + the number of entries.
#
# The server caches the graph of dataset NAME as CACHE_DIR/NAME-CONTENTHASH.esg (server/registry.cpp),
# CONTENTHASH being the 16 hex digits `essgraph dataset info --json` prints as content_hash, built with
# the default parameters; `essgraph graph build` with its defaults writes the same file (atomically,
# so a replica never reads half a file). Specs are resolved like the server does: "builtin" and absolute
# paths as they are, relative paths against the datasets file's folder.
#
# Environment: ESSGRAPH_DATASETS (default /etc/essgraph/datasets.json), ESSGRAPH_CACHE_DIR (default
# /var/lib/essgraph/cache), ESSGRAPH_THREADS (graph build threads; default: the tool's, all cores),
# ESSGRAPH_WAIT_TIMEOUT_S (default 1800), ESSGRAPH_WAIT_POLL_S (default 5), JOB_COMPLETION_INDEX
# (set by Kubernetes for Indexed Jobs); for the sharded precompute ESSGRAPH_SHARD_DATASET (the dataset's
# index as above), ESSGRAPH_SHARDS (the shard count), ESSGRAPH_SHARD_DIR (default /var/lib/essgraph/shards)
# and ESSGRAPH_ASSEMBLE_WAIT_S (default 86400); ESSGRAPH_SHARDED_DATASET (the index the precompute skips). Needs bash, jq and essgraph on PATH (all in the image).
set -euo pipefail

NAME="" SPEC=""
datasets="${ESSGRAPH_DATASETS:-/etc/essgraph/datasets.json}"
cache_dir="${ESSGRAPH_CACHE_DIR:-/var/lib/essgraph/cache}"

log() { echo "graphs.sh: $*" >&2; }
die() { log "error: $*"; exit 1; }

count() {
  if [ ! -f "$datasets" ]; then echo 1; return; fi
  local n
  n="$(jq -e '.datasets | length' "$datasets")" || die "$datasets: expected {\"datasets\": [...]}"
  echo $((n + 1))
}

# entry INDEX: sets NAME and SPEC (resolved as the server resolves it)
entry() {
  local i="$1"
  if [ "$i" -eq 0 ]; then NAME=builtin SPEC=builtin; return; fi
  NAME="$(jq -er --argjson i "$((i - 1))" '.datasets[$i].name | strings' "$datasets")" ||
    die "$datasets: entry $((i - 1)) has no string 'name'"
  SPEC="$(jq -er --argjson i "$((i - 1))" '.datasets[$i].spec | strings' "$datasets")" ||
    die "$datasets: entry $((i - 1)) has no string 'spec'"
  case "$SPEC" in
    builtin | /*) ;;
    *) SPEC="$(dirname "$datasets")/$SPEC" ;;
  esac
}

# graph_file NAME SPEC -> the path the server reads; loads the dataset to hash its content
graph_file() {
  local hash
  hash="$(essgraph dataset info "$2" --name "$1" --json | jq -er '.content_hash | strings')" ||
    die "dataset '$1' ($2) cannot be loaded"
  echo "$cache_dir/$1-$hash.esg"
}

precompute() {
  local i="${JOB_COMPLETION_INDEX:?JOB_COMPLETION_INDEX is not set (run as an Indexed Job)}" n file
  n="$(count)"
  if [ "$i" -ge "$n" ]; then
    log "index $i: nothing to do (the datasets file lists $((n - 1)) datasets besides builtin)"
    return 0
  fi
  if [ "${ESSGRAPH_SHARDED_DATASET:-}" = "$i" ]; then
    log "index $i: built by the sharded precompute (essgraph-distances, essgraph-assemble); nothing to do"
    return 0
  fi
  entry "$i"
  file="$(graph_file "$NAME" "$SPEC")"
  local threads=()
  [ -n "${ESSGRAPH_THREADS:-}" ] && threads=(--threads "$ESSGRAPH_THREADS")
  log "index $i: dataset '$NAME' ($SPEC) -> $file"
  mkdir -p "$cache_dir"
  # --reuse: a graph already in the store for this content and these parameters is kept as is.
  essgraph graph build "$SPEC" --name "$NAME" --reuse "${threads[@]}" --out "$file"
  [ -s "$file" ] || die "index $i: $file was not written"
  log "index $i: done"
}

# The sharded precompute (docs/deploy.md, "Sharded precompute"): one dataset's distances over many pods.
shard_dataset() {
  local i="${ESSGRAPH_SHARD_DATASET:?ESSGRAPH_SHARD_DATASET is not set (the dataset index: 0 builtin, i entry i-1)}"
  [ "$i" -lt "$(count)" ] || die "ESSGRAPH_SHARD_DATASET $i: the datasets file lists $(($(count) - 1)) besides builtin"
  entry "$i"
}

distances() {
  local k="${JOB_COMPLETION_INDEX:?JOB_COMPLETION_INDEX is not set (run as an Indexed Job)}"
  local n="${ESSGRAPH_SHARDS:?ESSGRAPH_SHARDS is not set}" dir threads=()
  shard_dataset
  dir="${ESSGRAPH_SHARD_DIR:-/var/lib/essgraph/shards}/$NAME"
  [ -n "${ESSGRAPH_THREADS:-}" ] && threads=(--threads "$ESSGRAPH_THREADS")
  log "shard $k of $n of dataset '$NAME' ($SPEC) -> $dir"
  # A valid shard already there is kept; a partial one was never written (atomic), so a retried pod
  # computes only what is missing.
  essgraph graph distances "$SPEC" --name "$NAME" --shards "$n" "${threads[@]}" --out "$dir"
}

assemble() {
  local dir file threads=()
  shard_dataset
  dir="${ESSGRAPH_SHARD_DIR:-/var/lib/essgraph/shards}/$NAME"
  file="$(graph_file "$NAME" "$SPEC")"
  [ -n "${ESSGRAPH_THREADS:-}" ] && threads=(--threads "$ESSGRAPH_THREADS")
  mkdir -p "$cache_dir"
  log "dataset '$NAME': the graph from the shards in $dir -> $file"
  essgraph graph build "$SPEC" --name "$NAME" --reuse "${threads[@]}" --distances "$dir" \
    --wait-shards "${ESSGRAPH_ASSEMBLE_WAIT_S:-86400}" --out "$file"
  [ -s "$file" ] || die "$file was not written"
  log "dataset '$NAME': done; the shards in $dir may be deleted"
}

wait_all() {
  local timeout="${ESSGRAPH_WAIT_TIMEOUT_S:-1800}" poll="${ESSGRAPH_WAIT_POLL_S:-5}" n i f
  local files=() start
  start="$(date +%s)"
  n="$(count)"
  for ((i = 0; i < n; i++)); do
    entry "$i"
    f="$(graph_file "$NAME" "$SPEC")"
    files+=("$f")
  done
  while :; do
    local missing=()
    for f in "${files[@]}"; do [ -s "$f" ] || missing+=("$f"); done
    if [ ${#missing[@]} -eq 0 ]; then
      log "all $n graphs are in the store"
      return 0
    fi
    if [ $(($(date +%s) - start)) -ge "$timeout" ]; then
      log "warning: after ${timeout} s still missing: ${missing[*]}; the server will build them itself" \
          "(is the precompute Job running? kubectl get job -l app.kubernetes.io/component=precompute)"
      return 0
    fi
    log "waiting for ${#missing[@]} of $n graphs: ${missing[*]}"
    sleep "$poll"
  done
}

list() {
  local n i f
  n="$(count)"
  for ((i = 0; i < n; i++)); do
    entry "$i"
    f="$(graph_file "$NAME" "$SPEC")"
    printf '%s\t%s\t%s\t%s\n' "$i" "$NAME" "$SPEC" "$f"
  done
}

case "${1:-}" in
  precompute) precompute ;;
  wait) wait_all ;;
  list) list ;;
  distances) distances ;;
  assemble) assemble ;;
  *) echo "usage: graphs.sh precompute|wait|list|distances|assemble" >&2; exit 2 ;;
esac

#!/usr/bin/env bash
# Builds the essgraph image (docker/Dockerfile) with podman, as these machines allow: no Docker engine
# and no registry but Debian's mirror (../shared/TOOLCHAIN.md, "Containers on these machines").
#
#   scripts/image.sh                 # install podman runc mmdebstrap (apt, idempotent), make the base
#                                    # images if missing, build localhost/essgraph:0.1.0
#   scripts/image.sh --if-missing    # build only when the image is not there yet (the container test)
#   scripts/image.sh --no-cache      # rebuild every layer (a cold build; the ccache mount is kept)
#   scripts/image.sh --conf          # only write containers.conf and print its path
#
# Exit 77 when podman cannot be installed or cannot run a container here (the container test then
# reports itself skipped); any other failure exits non-zero as usual.
#
# - The base images debian:bookworm and debian:bookworm-slim are made with mmdebstrap from the Debian
#   mirror (bookworm, bookworm-updates, bookworm-security: what the official images carry), imported and
#   tagged as docker.io/library/debian:TAG so that the Dockerfile's FROM lines resolve locally. The
#   tarballs are cached in ESSGRAPH_IMAGE_CACHE (default ~/.cache/essgraph/images): delete them to take
#   newer packages.
# - podman runs with CONTAINERS_CONF=$BUILD_DIR/image/containers.conf (written here, never in /etc:
#   no default ulimits, since setrlimit is not permitted here; cgroupfs; runc, since crun fails on the
#   hybrid cgroups) and `--network=host` for the build (apt reaches the mirror as the host does).
# - `--format docker`: an OCI image has no HEALTHCHECK field (podman would drop it with a warning).
# - The build log goes to $BUILD_DIR/image/build.log too; the figures (build seconds, image size) to
#   $BUILD_DIR/image/image.json.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$root/build}"
work="$build/image"
cache="${ESSGRAPH_IMAGE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/essgraph/images}"
image="${IMAGE:-localhost/essgraph:0.1.0}"
mirror="${DEBIAN_MIRROR:-http://deb.debian.org/debian}"
security="${DEBIAN_SECURITY_MIRROR:-http://deb.debian.org/debian-security}"

if_missing=0 no_cache=() conf_only=0
for a in "$@"; do
  case "$a" in
    --if-missing) if_missing=1 ;;
    --no-cache) no_cache=(--no-cache) ;;
    --conf) conf_only=1 ;;
    *) echo "usage: scripts/image.sh [--if-missing] [--no-cache] [--conf]" >&2; exit 2 ;;
  esac
done
say() { echo "image.sh: $*" >&2; }

# ---- containers.conf -------------------------------------------------------------------------------
mkdir -p "$work"
cat > "$work/containers.conf" <<'EOF'
# Written by scripts/image.sh (podman on the project's machines, ../shared/TOOLCHAIN.md "Containers").
[containers]
# setrlimit is not permitted here: no default ulimits.
default_ulimits = []

[engine]
cgroup_manager = "cgroupfs"
events_logger = "file"
# crun fails on the hybrid cgroups of these machines; runc works.
runtime = "runc"
EOF
export CONTAINERS_CONF="$work/containers.conf"
if [ "$conf_only" -eq 1 ]; then echo "$CONTAINERS_CONF"; exit 0; fi

# ---- packages (idempotent: scripts/setup.sh with a list) ------------------------------------------
if ! "$root/scripts/setup.sh" podman runc mmdebstrap; then
  say "cannot install podman runc mmdebstrap: no podman here"
  exit 77
fi
pm=(podman --runtime /usr/sbin/runc)

if [ "$if_missing" -eq 1 ] && "${pm[@]}" image exists "$image"; then
  say "$image is there (scripts/image.sh without --if-missing rebuilds it)"
  exit 0
fi

# ---- base images -------------------------------------------------------------------------------------
sources=("deb $mirror bookworm main" "deb $mirror bookworm-updates main" "deb $security bookworm-security main")
# What the official slim image leaves out (documentation, man pages, translations), as dpkg excludes:
# they stay in /etc/dpkg/dpkg.cfg.d/, so packages installed later are slimmed too.
slim_opts=(--dpkgopt='path-exclude=/usr/share/doc/*' --dpkgopt='path-include=/usr/share/doc/*/copyright'
           --dpkgopt='path-exclude=/usr/share/man/*' --dpkgopt='path-exclude=/usr/share/info/*'
           --dpkgopt='path-exclude=/usr/share/locale/*' --dpkgopt='path-exclude=/usr/share/lintian/*')
base_image() {  # TAG [mmdebstrap options...]
  local tag="$1"; shift
  local ref="docker.io/library/debian:$tag" tar="$cache/debian-$tag.tar"
  if "${pm[@]}" image exists "$ref"; then return; fi
  mkdir -p "$cache"
  if [ ! -s "$tar" ]; then
    say "making debian:$tag with mmdebstrap (minbase; about 80 s) into $tar"
    local t0=$SECONDS
    # (mmdebstrap takes the output format from the name: the partial file ends in .tar too)
    mmdebstrap --variant=minbase "$@" bookworm "$tar.part.tar" "${sources[@]}"
    mv "$tar.part.tar" "$tar"
    say "debian:$tag made in $((SECONDS - t0)) s ($(du -h "$tar" | cut -f1))"
  fi
  say "importing $tar as $ref"
  # As the official images: a PATH and bash as the default command (an imported tarball has neither).
  "${pm[@]}" import --quiet --change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
    --change 'CMD ["bash"]' "$tar" "localhost/debian:$tag" > /dev/null
  "${pm[@]}" tag "localhost/debian:$tag" "$ref"
}
base_image bookworm
base_image bookworm-slim "${slim_opts[@]}"
# Can podman run a container here at all? (Exit 77: the container test reports itself skipped.)
if ! probe=$("${pm[@]}" run --rm --network=none docker.io/library/debian:bookworm-slim true 2>&1); then
  say "podman cannot run a container here: $probe"
  exit 77
fi

# ---- the image ---------------------------------------------------------------------------------------
say "building $image from docker/Dockerfile (the project compiles from nothing: many minutes on 2 cores)"
say "log: $work/build.log"
t0=$(date +%s)
"${pm[@]}" build --pull=never --network=host --format docker "${no_cache[@]}" \
  -f "$root/docker/Dockerfile" -t "$image" "$root" 2>&1 | tee "$work/build.log"
t1=$(date +%s)
# `essgraph:0.1.0` is the same name to podman (short names resolve to localhost/ first).
size=$("${pm[@]}" image inspect --format '{{.Size}}' "$image")
id=$("${pm[@]}" image inspect --format '{{.Id}}' "$image")
printf '{"image": "%s", "id": "%s", "build_s": %d, "size_bytes": %s, "no_cache": %s, "when": "%s"}\n' \
  "$image" "$id" "$((t1 - t0))" "$size" "$([ ${#no_cache[@]} -gt 0 ] && echo true || echo false)" \
  "$(date -u +%FT%TZ)" > "$work/image.json"
say "built $image in $((t1 - t0)) s, $(awk -v s="$size" 'BEGIN { printf "%.0f MB", s / 1e6 }') ($work/image.json)"

#!/usr/bin/env bash
# make image-test: build the container image and check it (tests/image/check_image.py) against
# deploy/ and against `python -m smoothpath.service` run from this checkout.
#
# Works on a machine without Docker and without any image registry (only package registries):
#   - no Docker engine answering: installs Debian's docker.io (apt-get) and starts its dockerd with
#     no bridge and no iptables rules (every container and the build use --network host);
#   - no base image (BASE unset and no python:3.11-slim in the engine): installs mmdebstrap and
#     bootstraps a Debian bookworm root file system with python3, python3-venv and python3-pip,
#     imported as $BOOTSTRAP_BASE (kept in the engine's store for the next run);
#   - the host's CA bundle ($CA_BUNDLE) reaches pip in the build as a BuildKit secret only.
# At the end, also when a step fails or on Ctrl-C, it removes the containers it started, stops
# the dockerd it started (with its containerd) and unmounts what that daemon left mounted.
# Installed packages and images stay. On success the figures go to docs/container.md.
#
# Environment: BASE, IMAGE, BOOTSTRAP_BASE, CA_BUNDLE (empty: none), DOCKER (a client), PY.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

T0=$(date +%s.%N)
LOAD_START=$(cut -d' ' -f1 /proc/loadavg 2>/dev/null || echo unknown)
VERSION=$(sed -n 's/^version = "\(.*\)"/\1/p' pyproject.toml)
IMAGE=${IMAGE:-smoothpath:$VERSION}
BASE=${BASE:-}
BOOTSTRAP_BASE=${BOOTSTRAP_BASE:-smoothpath-base:bookworm-python3}
CA_BUNDLE=${CA_BUNDLE-/etc/ssl/certs/ca-certificates.crt}
PY=${PY:-.venv/bin/python}
DOC=docs/container.md
RUN_ID="$$-$(date +%s)"
LABEL="smoothpath.image-test=$RUN_ID"
WORK=$(mktemp -d "${TMPDIR:-/tmp}/smoothpath-image-test.XXXXXX")

DOCKER_CLIENT=""      # the docker client in use
DOCKERD_PID=""        # the dockerd this script started (none: an engine was already running)
CONTAINERD_PID=""     # the containerd that dockerd started
INSTALL_PID=""        # make install, in the background
BOOTSTRAP_PID=""      # mmdebstrap, in the background
BOOTSTRAP_T0=""
BOOT=""               # mmdebstrap's directory (a tmpfs where there is one)
APT_UPDATED=""
BASE_HOW="present"
declare -A PHASE=()

log() { printf 'image-test: %s\n' "$*" >&2; }
die() { log "error: $*"; exit 1; }
need_root() { [ "$(id -u)" -eq 0 ] || die "$* needs root (or a running Docker engine that has the base image)"; }
now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }

# ---------------------------------------------------------------------------------------- cleanup

alive() { [ -n "$1" ] && kill -0 "$1" 2>/dev/null; }

stop_pid() {  # stop_pid PID SECONDS: SIGTERM, then SIGKILL after SECONDS
  local pid=$1 i
  alive "$pid" || return 0
  kill -TERM "$pid" 2>/dev/null || true
  for ((i = 0; i < $2 * 10; i++)); do alive "$pid" || return 0; sleep 0.1; done
  log "pid $pid did not stop in $2 s: SIGKILL"
  kill -KILL "$pid" 2>/dev/null || true
}

stop_group() {  # stop_group PID: a job started with setsid (its own process group), and wait for it
  local pid=$1
  [ -n "$pid" ] || return 0
  if alive "$pid"; then
    kill -TERM -- "-$pid" 2>/dev/null || kill -TERM "$pid" 2>/dev/null
  fi
  wait "$pid" 2>/dev/null
  return 0
}

mounts_under() {  # mount points under the given directories, deepest first
  local dirs=("$@")
  awk '{ print $2 }' /proc/mounts | while read -r point; do
    for dir in "${dirs[@]}"; do
      case "$point" in "$dir"|"$dir"/*) echo "$point" ;; esac
    done
  done | sort -r | uniq
}

release() {  # stop and remove what this run started; safe to call twice
  set +e
  stop_group "$INSTALL_PID"
  stop_group "$BOOTSTRAP_PID"
  INSTALL_PID=""
  BOOTSTRAP_PID=""
  if [ -n "$DOCKER_CLIENT" ] && "$DOCKER_CLIENT" info >/dev/null 2>&1; then
    local ids
    ids=$("$DOCKER_CLIENT" ps -aq --filter "label=$LABEL")
    if [ -n "$ids" ]; then
      log "removing containers left by the checks: $(echo $ids)"
      # shellcheck disable=SC2086
      "$DOCKER_CLIENT" rm --force $ids >/dev/null
    fi
  fi
  if [ -n "$DOCKERD_PID" ]; then
    log "stopping the dockerd this run started (pid $DOCKERD_PID)"
    stop_pid "$DOCKERD_PID" 60
    wait "$DOCKERD_PID" 2>/dev/null
    stop_pid "$CONTAINERD_PID" 20
    # dockerd leaves its network namespace file mounted (/run/docker/netns/default)
    local point
    for point in $(mounts_under /run/docker /var/run/docker /var/lib/docker /run/containerd); do
      umount "$point" 2>/dev/null || umount --lazy "$point" 2>/dev/null || log "could not unmount $point"
    done
    DOCKERD_PID=""
    CONTAINERD_PID=""
  fi
  for point in $(mounts_under "$WORK" ${BOOT:+"$BOOT"}); do  # mmdebstrap's, had it been killed
    umount --lazy "$point" 2>/dev/null || log "could not unmount $point"
  done
  [ -z "$BOOT" ] || rm -rf "$BOOT"
  rm -rf "$WORK"
  set -e
}

on_exit() {
  local status=$?
  trap - EXIT INT TERM
  release
  if [ "$status" -ne 0 ]; then log "FAILED (exit $status) after $(since "$T0") s"; fi
  exit "$status"
}
trap on_exit EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# ------------------------------------------------------------------------------ docker and dockerd

apt_install() {
  command -v apt-get >/dev/null 2>&1 || die "no apt-get: install $* by hand"
  need_root "apt-get install $*"
  if [ -z "$APT_UPDATED" ]; then
    env DEBIAN_FRONTEND=noninteractive apt-get update -qq
    APT_UPDATED=1
  fi
  log "apt-get install $*"
  env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "$@" >"$WORK/apt.log" 2>&1 \
    || { tail -n 30 "$WORK/apt.log" >&2; die "apt-get install $* failed"; }
}

can_build() {  # a client that builds with BuildKit: a buildx plugin, or a client before 23 (built in)
  local major
  "$1" buildx version >/dev/null 2>&1 && return 0
  major=$("$1" --version 2>/dev/null | sed -n 's/^Docker version \([0-9]*\)\..*/\1/p')
  [ -n "$major" ] && [ "$major" -lt 23 ]
}

pick_client() {
  local candidate path
  for candidate in ${DOCKER:-} docker /usr/bin/docker; do
    path=$(command -v "$candidate" 2>/dev/null) || continue
    if can_build "$path"; then echo "$path"; return 0; fi
  done
  return 1
}

start_dockerd() {
  local dockerd launched i
  dockerd=$(command -v dockerd 2>/dev/null || echo /usr/sbin/dockerd)
  [ -x "$dockerd" ] || die "no dockerd"
  need_root "starting dockerd"
  log "starting $dockerd (no bridge, no iptables; log $WORK/dockerd.log)"
  # its own session: Ctrl-C reaches this script, which stops the daemon last
  setsid "$dockerd" --bridge=none --iptables=false --ip6tables=false --pidfile "$WORK/dockerd.pid" \
    >"$WORK/dockerd.log" 2>&1 </dev/null &
  launched=$!
  for ((i = 0; i < 600; i++)); do
    if [ -z "$DOCKERD_PID" ] && [ -s "$WORK/dockerd.pid" ]; then DOCKERD_PID=$(cat "$WORK/dockerd.pid"); fi
    if [ -n "$DOCKERD_PID" ] && "$DOCKER_CLIENT" info >/dev/null 2>&1; then break; fi
    if ! alive "$launched" && ! alive "$DOCKERD_PID"; then
      tail -n 30 "$WORK/dockerd.log" >&2
      die "dockerd exited"
    fi
    sleep 0.1
  done
  "$DOCKER_CLIENT" info >/dev/null 2>&1 || { tail -n 30 "$WORK/dockerd.log" >&2; die "dockerd did not answer in 60 s"; }
  CONTAINERD_PID=$(pgrep -P "$DOCKERD_PID" containerd | head -n 1 || true)
}

engine() {
  local t
  t=$(now)
  DOCKER_CLIENT=$(pick_client || true)
  if [ -n "$DOCKER_CLIENT" ] && "$DOCKER_CLIENT" info >/dev/null 2>&1; then
    log "using the running Docker engine ($DOCKER_CLIENT)"
    return
  fi
  if [ -z "$DOCKER_CLIENT" ] || ! { command -v dockerd >/dev/null 2>&1 || [ -x /usr/sbin/dockerd ]; }; then
    # no engine was ever here, so no base image either (unless BASE names one): the bootstrap
    # starts now, beside the engine's installation
    if [ -z "$BASE" ] || [ "$BASE" = "$BOOTSTRAP_BASE" ]; then start_bootstrap; fi
    apt_install docker.io
    DOCKER_CLIENT=$(pick_client) || die "no docker client that builds with BuildKit (a buildx plugin, or Debian's docker.io)"
  fi
  start_dockerd
  PHASE[engine]=$(since "$t")
}

# ---------------------------------------------------------------------------------------- the base

# mmdebstrap works in memory where it can (a tmpfs: no disk writes, no fsync) and writes the
# base's tarball there; dpkg's unsafe-io is safe for a root file system that is thrown away.
start_bootstrap() {
  local shm
  [ -z "$BOOTSTRAP_PID" ] || return 0
  BOOTSTRAP_T0=$(now)
  need_root "bootstrapping the base with mmdebstrap"
  command -v mmdebstrap >/dev/null 2>&1 || apt_install mmdebstrap
  BOOT="$WORK/bootstrap"
  shm=$(df --output=avail -k /dev/shm 2>/dev/null | tail -n 1 || echo 0)
  if [ "$(stat -f -c %T /dev/shm 2>/dev/null)" = tmpfs ] && [ "${shm:-0}" -gt 2097152 ]; then
    BOOT=$(mktemp -d /dev/shm/smoothpath-image-test.XXXXXX)
  fi
  mkdir -p "$BOOT"
  log "bootstrapping $BOOTSTRAP_BASE: Debian bookworm (minbase) with python3, python3-venv, python3-pip (in $BOOT)"
  # documentation (but the copyright files), manual pages and translations left out, as the slim
  # images do: deleted by a hook at the end (dpkg's path-exclude makes mmdebstrap's extraction of
  # the essential packages several times slower)
  setsid --wait env TMPDIR="$BOOT" mmdebstrap --quiet --variant=minbase --include=python3,python3-venv,python3-pip \
    --aptopt='Acquire::Languages "none"' --dpkgopt=force-unsafe-io \
    --customize-hook='find "$1/usr/share/doc" -mindepth 2 ! -name copyright ! -type d -delete' \
    --customize-hook='rm -rf "$1"/usr/share/man/* "$1"/usr/share/info/* "$1"/usr/share/locale/*' \
    bookworm "$BOOT/base.tar" >"$WORK/mmdebstrap.log" 2>&1 </dev/null &
  BOOTSTRAP_PID=$!
}

finish_bootstrap() {
  start_bootstrap
  if ! wait "$BOOTSTRAP_PID"; then
    BOOTSTRAP_PID=""
    tail -n 30 "$WORK/mmdebstrap.log" >&2
    die "bootstrapping the base failed (mmdebstrap)"
  fi
  BOOTSTRAP_PID=""
  "$DOCKER_CLIENT" import --change 'ENV LANG=C.UTF-8' --change 'CMD ["python3"]' "$BOOT/base.tar" "$BOOTSTRAP_BASE" \
    >/dev/null || die "docker import of the base failed"
  rm -rf "$BOOT"
  BASE_HOW="bootstrapped by this run with mmdebstrap"
  PHASE[base]=$(since "$BOOTSTRAP_T0")
}

choose_base() {
  if [ -z "$BASE" ]; then
    if "$DOCKER_CLIENT" image inspect python:3.11-slim >/dev/null 2>&1; then
      BASE=python:3.11-slim
    else
      BASE=$BOOTSTRAP_BASE
    fi
  fi
  if ! "$DOCKER_CLIENT" image inspect "$BASE" >/dev/null 2>&1; then
    [ "$BASE" = "$BOOTSTRAP_BASE" ] || die "base image $BASE is not in the engine (pull or load it first; BASE= to bootstrap one)"
    finish_bootstrap
  elif [ -n "$BOOTSTRAP_PID" ]; then  # the engine had it after all
    stop_group "$BOOTSTRAP_PID"
    BOOTSTRAP_PID=""
  fi
  log "base image: $BASE ($BASE_HOW)"
}

# --------------------------------------------------------------------------------------------- run

log "checking $IMAGE (work directory $WORK)"
# the checkout's environment (the reference server and the checks), beside the image's build
setsid --wait make --no-print-directory install >"$WORK/install.log" 2>&1 </dev/null &
INSTALL_PID=$!

engine
choose_base

CANARY="smoothpath-image-test-canary-$RUN_ID-$RANDOM$RANDOM"
BUNDLE=""
if [ -n "$CA_BUNDLE" ] && [ -s "$CA_BUNDLE" ]; then
  # the host's bundle with one comment line more (ignored by TLS): the checks look for it in the image
  BUNDLE="$WORK/ca-bundle.pem"
  { cat "$CA_BUNDLE"; printf '\n# %s\n' "$CANARY"; } >"$BUNDLE"
else
  CANARY=""
fi

t=$(now)
log "building $IMAGE (make image; log $WORK/build.log)"
make --no-print-directory image DOCKER="$DOCKER_CLIENT" BASE="$BASE" IMAGE="$IMAGE" CA_BUNDLE="$BUNDLE" \
  >"$WORK/build.log" 2>&1 || { tail -n 60 "$WORK/build.log" >&2; die "make image failed"; }
PHASE[build]=$(since "$t")
# earlier builds of the tag, now untagged
"$DOCKER_CLIENT" image prune --force --filter "label=org.opencontainers.image.title=smoothpath" >/dev/null || true

t=$(now)
if ! wait "$INSTALL_PID"; then
  INSTALL_PID=""
  tail -n 30 "$WORK/install.log" >&2
  die "make install failed"
fi
INSTALL_PID=""
PHASE[install_wait]=$(since "$t")

t=$(now)
log "checking the image (tests/image/check_image.py)"
set +e
SMOOTHPATH_IMAGE_TEST_IMAGE="$IMAGE" SMOOTHPATH_IMAGE_TEST_DOCKER="$DOCKER_CLIENT" \
SMOOTHPATH_IMAGE_TEST_LABEL="$LABEL" SMOOTHPATH_IMAGE_TEST_CANARY="$CANARY" \
SMOOTHPATH_IMAGE_TEST_REPORT="$WORK/figures.json" \
  "$PY" -m pytest -p no:cacheprovider -o addopts= -v --tb=short -rs --durations=5 tests/image/check_image.py 2>&1 | tee "$WORK/checks.log"
checks=${PIPESTATUS[0]}
set -e
PHASE[checks]=$(since "$t")
[ "$checks" -eq 0 ] || exit "$checks"
PASSED=$(grep -oE "[0-9]+ passed" "$WORK/checks.log" | tail -n 1 | cut -d" " -f1 || true)
SKIPPED=$(grep -oE "[0-9]+ skipped" "$WORK/checks.log" | tail -n 1 | cut -d" " -f1 || true)
ENGINE=$("$DOCKER_CLIENT" version --format '{{.Server.Version}}' 2>/dev/null || echo unknown)
STARTED_ENGINE=$([ -n "$DOCKERD_PID" ] && echo yes || echo no)
FIGURES=$(cat "$WORK/figures.json")

# everything this run started stops before the figures are written: the duration includes it
t=$(now)
release
PHASE[stop]=$(since "$t")
DURATION=$(since "$T0")

phases=""
for key in engine base build install_wait checks stop; do
  [ -n "${PHASE[$key]:-}" ] && phases="$phases $key=${PHASE[$key]}"
done
FIGURES="$FIGURES" PASSED="${PASSED:-0}" SKIPPED="${SKIPPED:-0}" DURATION="$DURATION" PHASES="$phases" \
BASE="$BASE" BASE_HOW="$BASE_HOW" ENGINE="$ENGINE" STARTED_ENGINE="$STARTED_ENGINE" DOC="$DOC" \
LOAD="$LOAD_START $(cut -d' ' -f1 /proc/loadavg 2>/dev/null || echo unknown)" \
  "$PY" scripts/image_test_report.py
log "passed in $DURATION s (phases:$phases); figures in $DOC"

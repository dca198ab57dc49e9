#!/usr/bin/env bash
# Builds the root Dockerfile with Debian's podman and runs the image for real:
# it runs confined as deploy/k8s runs it, the image's HEALTHCHECK
# (grpc.health.v1 through `trajopt health`) turns healthy; from the host's
# network through the published ports: `trajopt health`, a plan of the demo
# problem, a robot with an STL mesh (parsed in the server's sandbox) and
# /metrics; the server process is not root, SIGTERM drains and exits 0; and
# the image size.
#
#   sudo deploy/image-test.sh
#
# No image registry is reachable, so the Debian 12 bases the Dockerfile names
# (debian:12, debian:12-slim) are made here with debootstrap from the Debian
# archive apt uses (/etc/apt/sources.list*) and `podman import`, once: a base
# image that exists is kept. podman runs with runc and no default ulimits
# (crun fails on these machines: cgroups in hybrid mode, rlimits), from a
# containers.conf of its own (CONTAINERS_CONF), so the system's is untouched.
#
# Runs as root, installs what it needs with apt-get, is idempotent (every
# layer and the ccache of the build stage are cached) and removes its
# containers on exit. Environment: TRAJOPT_IMAGE (trajopt-service:latest),
# TRAJOPT_IMAGE_TEST_PORT (50351) and TRAJOPT_IMAGE_TEST_METRICS_PORT (9664) on
# 127.0.0.1, TRAJOPT_IMAGE_TEST_DIR (/var/lib/trajopt-image-test: logs,
# containers.conf, the temporary root file system).
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$PWD

image=${TRAJOPT_IMAGE:-trajopt-service:latest}
port=${TRAJOPT_IMAGE_TEST_PORT:-50351}
metrics_port=${TRAJOPT_IMAGE_TEST_METRICS_PORT:-9664}
state=${TRAJOPT_IMAGE_TEST_DIR:-/var/lib/trajopt-image-test}
container=trajopt-image-test
base=docker.io/library/debian:12
slim=docker.io/library/debian:12-slim
suite=bookworm

step=start
summary=()
say() { echo "image-test: $*"; }
begin() {
  step=$1
  step_start=$(date +%s.%N)
  say "== $step"
}
# Ends the current step: its time goes into the summary.
took() {
  local seconds
  seconds=$(awk -v a="$step_start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
  summary+=("$(printf '%-26s %8s s  %s' "$step" "$seconds" "${1:-}")")
}
fail() {
  echo "image-test: $*" >&2
  exit 1
}
# Runs a long command with its output in a log file, shown (the end of it)
# only when it fails.
logged() {
  local log=$state/logs/$1.log
  shift
  if ! "$@" >"$log" 2>&1; then
    tail -n 40 "$log" >&2
    fail "'$*' failed; full log: $log"
  fi
}

on_exit() {
  local code=$?
  trap - EXIT
  if [ "$code" -ne 0 ]; then
    echo "image-test: FAILED at step '$step' (exit $code)" >&2
    if podman container exists "$container" 2>/dev/null; then
      echo "image-test: the server container's last log lines:" >&2
      podman logs --tail 20 "$container" >&2 2>&1 || true
    fi
  fi
  if command -v podman >/dev/null; then
    podman rm -f -i -t 0 "$container" "$container-cli" >/dev/null 2>&1 || true
  fi
  exit "$code"
}
trap on_exit EXIT

[ "$(id -u)" -eq 0 ] || fail "run as root (sudo $0): apt-get, debootstrap and podman need it"

begin packages
packages=(podman runc netavark iptables debootstrap debian-archive-keyring)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${db:Status-Status}' "$p" 2>/dev/null | grep -qx installed || missing+=("$p")
done
mkdir -p "$state/logs"
if [ ${#missing[@]} -gt 0 ]; then
  say "installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  logged apt-get-update apt-get update -qq
  # runc named here, so apt does not pick crun for podman's "crun | runc".
  logged apt-get-install apt-get install -y --no-install-recommends "${missing[@]}"
fi
cat >"$state/containers.conf" <<'EOF'
# deploy/image-test.sh: crun fails on these machines (cgroups in hybrid mode,
# rlimits); runc with no default ulimits works.
[containers]
default_ulimits = []

[engine]
runtime = "runc"

[network]
network_backend = "netavark"
EOF
export CONTAINERS_CONF=$state/containers.conf
podman rm -f -i -t 0 "$container" "$container-cli" >/dev/null
say "$(podman --version), runtime $(podman info --format '{{.Host.OCIRuntime.Name}}'), cgroups $(podman info --format '{{.Host.CgroupsVersion}}')"
took "${missing[*]:-all present}"

# The Debian entries apt uses, "URI SUITE COMPONENT...", one a line, from
# one-line (*.list) and deb822 (*.sources) files, for the $suite suites only.
debian_sources() {
  local file
  for file in /etc/apt/sources.list /etc/apt/sources.list.d/*.list; do
    [ -f "$file" ] || continue
    sed -e 's/#.*//' -e 's/\[[^]]*\]//' "$file" | awk '$1 == "deb" { $1 = ""; print substr($0, 2) }'
  done
  for file in /etc/apt/sources.list.d/*.sources; do
    [ -f "$file" ] || continue
    awk 'BEGIN { RS = ""; FS = "\n" }
      {
        split("", field)
        for (i = 1; i <= NF; i++) {
          if ($i ~ /^[#[:space:]]/ || !index($i, ":")) continue
          n = index($i, ":")
          value = substr($i, n + 1)
          gsub(/^[[:space:]]+|[[:space:]]+$/, "", value)
          field[tolower(substr($i, 1, n - 1))] = value
        }
        if (field["types"] !~ /(^| )deb( |$)/ || tolower(field["enabled"]) == "no") next
        uris = split(field["uris"], uri, /[[:space:]]+/)
        suites = split(field["suites"], s, /[[:space:]]+/)
        for (u = 1; u <= uris; u++) for (j = 1; j <= suites; j++) print uri[u], s[j], field["components"]
      }' "$file"
  done | awk -v suite="$suite" '$2 ~ "^" suite "(-[a-z]+)?$"'
}

begin debootstrap
if podman image exists "$base" && podman image exists "$slim"; then
  took "cached: $base, $slim"
else
  sources=$(debian_sources)
  read -r mirror _ components <<<"$(awk -v suite="$suite" '$2 == suite' <<<"$sources" | head -n 1)"
  [ -n "${mirror:-}" ] || fail "no '$suite' entry in /etc/apt/sources.list* to debootstrap from"
  say "debootstrap $suite from $mirror (${components// /,})"
  rootfs=$state/rootfs
  # --one-file-system: never into a /proc or /sys a killed debootstrap left.
  rm -rf --one-file-system "$rootfs"
  logged debootstrap debootstrap --variant=minbase --components="${components// /,}" \
    --keyring=/usr/share/keyrings/debian-archive-keyring.gpg "$suite" "$rootfs" "$mirror"
  took "debootstrap $suite (minbase)"
  begin "base import"
  # apt in the image uses the same archive as apt here: its Debian entries,
  # and the local settings (owned by no package) about reaching it, such as
  # Acquire::Check-Valid-Until for an archive snapshot.
  awk '{ print "deb", $0 }' <<<"$sources" >"$rootfs/etc/apt/sources.list"
  for conf in /etc/apt/apt.conf.d/*; do
    if ! dpkg -S "$conf" >/dev/null 2>&1 && grep -q '^Acquire::' "$conf"; then
      cp "$conf" "$rootfs/etc/apt/apt.conf.d/"
    fi
  done
  rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/cache/apt/*.bin \
    "$rootfs"/var/lib/apt/lists/* "$rootfs/etc/hostname" "$rootfs/etc/resolv.conf"
  import_rootfs() {
    tar --numeric-owner --xattrs -C "$rootfs" -c . | podman import --change 'CMD ["bash"]' - "$1"
  }
  logged import-base import_rootfs "$base"
  # The slim variant as Debian's: no documentation, manual pages or
  # translations, now or from packages installed later.
  cat >"$rootfs/etc/dpkg/dpkg.cfg.d/docker" <<'EOF'
path-exclude /usr/share/doc/*
path-include /usr/share/doc/*/copyright
path-exclude /usr/share/man/*
path-exclude /usr/share/groff/*
path-exclude /usr/share/info/*
path-exclude /usr/share/lintian/*
path-exclude /usr/share/linda/*
path-exclude /usr/share/locale/*
EOF
  find "$rootfs/usr/share/doc" -mindepth 1 -not -name copyright -not -type d -delete
  rm -rf "$rootfs"/usr/share/{man,groff,info,lintian,linda,locale}/*
  logged import-slim import_rootfs "$slim"
  rm -rf --one-file-system "$rootfs"
  took "$base, $slim"
fi

begin "image build"
# --format docker keeps the HEALTHCHECK (OCI images have none); the build's
# RUN steps use the host's network to reach the Debian archive. A podman
# build stopped by SIGTERM exits 0: only a fresh image id file means it built.
rm -f "$state/image.id"
logged build podman build --pull=never --format docker --network host \
  --iidfile "$state/image.id" -t "$image" -f Dockerfile .
[ -s "$state/image.id" ] || fail "podman build wrote no image id: it did not finish"
took "$image $(cut -c 8-19 "$state/image.id")"

begin "start until healthy"
# podman's HEALTHCHECK timers are systemd units, and no systemd runs here:
# podman says so on every start and stop of the server container. The checks
# below run the HEALTHCHECK themselves (podman healthcheck run).
no_timer_noise() { grep -v 'unable to get systemd connection' >&2 || true; }
# Confined as deploy/k8s runs it: read-only root file system (no tmpfs
# either), no capabilities, no privilege gain.
podman run -d --name "$container" -p "127.0.0.1:$port:50051" -p "127.0.0.1:$metrics_port:9464" \
  --read-only --read-only-tmpfs=false --cap-drop ALL --security-opt no-new-privileges \
  "$image" >/dev/null 2> >(no_timer_noise)
health=
for _ in $(seq 1 60); do
  [ "$(podman inspect -f '{{.State.Running}}' "$container")" = true ] ||
    fail "the server container exited (code $(podman inspect -f '{{.State.ExitCode}}' "$container"))"
  if podman healthcheck run "$container" >/dev/null 2>&1; then
    health=$(podman inspect -f '{{.State.Health.Status}}' "$container")
    break
  fi
  sleep 0.5
done
[ "$health" = healthy ] || fail "the image's HEALTHCHECK did not turn healthy within 30 s (status '$health')"
say "HEALTHCHECK: $health"
took "HEALTHCHECK $health"

# The image's CLI in the host's network namespace: it reaches the server only
# through the port published on the host's 127.0.0.1. /mesh holds
# tests/data/mesh_bot, a robot whose base collides as an STL mesh, which the server
# parses in its sandbox (a forked child under seccomp and rlimits).
cli() {
  podman run --rm --name "$container-cli" --network host --no-healthcheck \
    -v "$repo/models/demo_arm:/demo:ro" -v "$repo/tests/data/mesh_bot:/mesh:ro" \
    --entrypoint /opt/trajopt/bin/trajopt "$image" --server "127.0.0.1:$port" "$@"
}

begin "health through the port"
reply=$(cli --timeout-s 5 health) || fail "trajopt health through 127.0.0.1:$port: $reply"
say "trajopt health: $reply"
[[ $reply == *SERVING* ]] || fail "health through 127.0.0.1:$port is not SERVING: $reply"
took "$reply"

begin "plan through the port"
output=$(cli plan --robot /demo/demo_arm.urdf --srdf /demo/demo_arm.srdf \
  --scene /demo/scene.yaml --request /demo/request.yaml 2>&1) || {
  echo "$output" >&2
  fail "the plan through 127.0.0.1:$port failed"
}
result=$(grep '^success:' <<<"$output") || {
  echo "$output" >&2
  fail "the plan printed no result line"
}
say "plan result: $result"
[[ $result == "success: yes  collision_free: yes"* ]] || fail "the plan did not succeed"
took "success, collision free"

begin "mesh robot registration"
reply=$(cli robots add /mesh/mesh_bot.urdf 2>&1) || {
  echo "$reply" >&2
  fail "registering a robot with an STL mesh failed (the mesh sandbox in the container?)"
}
say "robots add (STL mesh): $reply"
took "registered"

begin "metrics through the port"
exec 3<>"/dev/tcp/127.0.0.1/$metrics_port" || fail "nothing listens on 127.0.0.1:$metrics_port"
printf 'GET /metrics HTTP/1.0\r\nHost: localhost\r\n\r\n' >&3
metrics=$(cat <&3)
exec 3<&-
plans=$(awk '/^trajopt_plan_duration_seconds_count/ { n += $NF } END { print n + 0 }' <<<"$metrics")
say "/metrics: $plans plan(s) in trajopt_plan_duration_seconds_count"
[ "$plans" -ge 1 ] || fail "/metrics on 127.0.0.1:$metrics_port counts no plan"
took "$plans plan(s) counted"

begin "server user"
pid=$(podman inspect -f '{{.State.Pid}}' "$container")
# Real, effective, saved and file-system uid of the process on the host (no
# user namespace: the same as in the container).
read -r ruid euid suid fsuid < <(awk '/^Uid:/ { print $2, $3, $4, $5 }' "/proc/$pid/status")
user=$(podman top "$container" user | tail -n 1)
say "process $(cat "/proc/$pid/comm") (host pid $pid): uids $ruid $euid $suid $fsuid, user '$user' in the container"
for uid in "$ruid" "$euid" "$suid" "$fsuid"; do
  [ "$uid" -ne 0 ] || fail "the server runs as root"
done
took "uid $euid ($user)"

begin "graceful stop"
podman stop -t 30 "$container" >/dev/null 2> >(no_timer_noise)
code=$(podman inspect -f '{{.State.ExitCode}}' "$container")
say "exit code after SIGTERM: $code"
[ "$code" -eq 0 ] || fail "the server exited $code after SIGTERM, not 0"
took "exit $code"

size=$(podman image inspect -f '{{.Size}}' "$image")
slim_size=$(podman image inspect -f '{{.Size}}' "$slim")
mib() { awk -v b="$1" 'BEGIN { printf "%.1f MiB", b / 1048576 }'; }
say "image $image: $(mib "$size") ($(mib "$slim_size") of it the debian:12-slim base)"
say "summary:"
printf '  %s\n' "${summary[@]}"
say "passed"

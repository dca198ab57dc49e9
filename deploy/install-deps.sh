#!/usr/bin/env bash
# Installs exactly the Debian 12 packages that building, testing and running
# trajopt-service need. Idempotent: when everything is present it only checks
# (well under a second) and installs nothing.
#
# Why each group is here:
#   toolchain        build-essential cmake pkg-config ccache mold (links the
#                    test binaries about four times as fast as ld.bfd)
#                    clang-14 libclang-rt-14-dev (libFuzzer and clang's
#                    sanitizer runtimes, for deploy/fuzz.sh: GCC has no
#                    libFuzzer, and clang-14 only recommends the runtimes,
#                    which --no-install-recommends would leave out)
#   engine           libeigen3-dev libbullet-dev (GJK/EPA signed distance)
#                    libbullet-extras-dev (HACD: convex decomposition of
#                    concave meshes, libHACD-float64)
#                    liburdfdom-dev libtinyxml2-dev (URDF/SRDF) libassimp-dev
#                    (OBJ/STL/DAE meshes) libqhull-dev (convex hulls)
#                    libfcl-dev (independent collision validator)
#                    libompl-dev (RRTConnect baseline in the benchmark)
#                    libyaml-cpp-dev nlohmann-json3-dev (MoveIt YAML, TrajOpt JSON)
#   service          libgrpc++-dev libprotobuf-dev protobuf-compiler
#                    protobuf-compiler-grpc libspdlog-dev libcli11-dev
#                    libcpp-httplib-dev (Prometheus /metrics: prometheus-cpp is
#                    not packaged in Debian 12) libseccomp-dev (the mesh
#                    parser's sandbox)
#                    golang-etcd-server-dev (etcd's v3 .proto files, which the
#                    etcd client's stubs are generated from) etcd-server (where
#                    replicas share cells; its tests start a real one)
#   tests/benchmarks libgtest-dev libgmock-dev libbenchmark-dev
#                    coinor-libipopt-dev (reference QP backend for cross-checks)
#                    python3-grpcio python3-grpc-tools (a second-language client)
#                    python3-numpy python3-yaml python3-tqdm python3-setuptools
#                    python3-wheel python3-venv python3-pytest (the Python
#                    package client/python, installed offline into a venv by its tests)
#                    prometheus (promtool and a real scraper) nginx-light (gRPC
#                    load balancer for the multi-replica test) openssl (the
#                    security test's throwaway CA and certificates;
#                    deploy/make-secrets.sh)
#   viewer           libjs-three (three.js r111, compiled into the server's
#                    /viewer/ page and `trajopt plan --html`) chromium
#                    python3-websocket (the viewer's test drives headless
#                    Chromium over its DevTools protocol; chromium is 123 MB to
#                    fetch and 425 MB installed with its libraries, about 30 s)
set -euo pipefail

packages=(
  build-essential cmake pkg-config ccache mold clang-14 libclang-rt-14-dev
  libeigen3-dev libbullet-dev libbullet-extras-dev liburdfdom-dev libtinyxml2-dev libassimp-dev
  libqhull-dev libfcl-dev libompl-dev libyaml-cpp-dev nlohmann-json3-dev
  libgrpc++-dev libprotobuf-dev protobuf-compiler protobuf-compiler-grpc
  libspdlog-dev libcli11-dev libcpp-httplib-dev libseccomp-dev
  etcd-server golang-etcd-server-dev
  libgtest-dev libgmock-dev libbenchmark-dev coinor-libipopt-dev
  python3-grpcio python3-grpc-tools python3-numpy python3-yaml python3-tqdm python3-setuptools
  python3-wheel python3-venv python3-pytest prometheus nginx-light openssl
  libjs-three chromium python3-websocket
)

missing=()
for p in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${db:Status-Status}' "$p" 2>/dev/null || true)
  [ "$status" = "installed" ] || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
  echo "install-deps: missing packages: ${missing[*]}" >&2
  echo "install-deps: run as root (sudo $0) to install them with apt-get" >&2
  exit 1
fi

echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y --no-install-recommends "${missing[@]}"

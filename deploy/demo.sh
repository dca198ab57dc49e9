#!/usr/bin/env bash
# The main job on a new machine: install the Debian packages, build a Release
# build in build/, start trajopt-server on loopback with the built-in demo arm
# (models/demo_arm), and plan the demo problem through it with the `trajopt`
# client, which prints live progress and the result. The server is stopped
# (SIGTERM, graceful drain) when the plan is done.
set -euo pipefail
cd "$(dirname "$0")/.."

./deploy/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DTRAJOPT_BUILD_TESTS=OFF
cmake --build build -j"$(nproc)" --target trajopt-server trajopt

port=${TRAJOPT_DEMO_PORT:-50151}
metrics_port=${TRAJOPT_DEMO_METRICS_PORT:-9564}
# Without --model-dir the server loads the built-in demo robot (models/).
build/bin/trajopt-server --listen "127.0.0.1:${port}" --metrics-listen "127.0.0.1:${metrics_port}" &
server=$!
trap 'kill -TERM "$server" 2>/dev/null; wait "$server" 2>/dev/null || true' EXIT

for _ in $(seq 1 60); do
  build/bin/trajopt --server "127.0.0.1:${port}" --timeout-s 1 health >/dev/null 2>&1 && break
  sleep 0.5
done
build/bin/trajopt --server "127.0.0.1:${port}" health
build/bin/trajopt --server "127.0.0.1:${port}" plan \
  --robot models/demo_arm/demo_arm.urdf --srdf models/demo_arm/demo_arm.srdf \
  --scene models/demo_arm/scene.yaml --request models/demo_arm/request.yaml

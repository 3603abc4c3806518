#!/usr/bin/env bash
# Regenerate the flight logs of sitl_logs/ with the full chain: plan the paper scenario at 50 m,
# run `sim-vehicle`, `upload --start --wait` through MAVSDK, keep the vehicle's .tlog.
#     PYTHON=/path/to/venv/bin/python sitl_logs/make_logs.sh
set -euo pipefail
cd "$(dirname "$0")/.."
py=${PYTHON:-python3}
mg() { "$py" -m mission "$@"; }
free_port() { "$py" -c 'import socket; s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }

# fly PLAN TLOG [sim-vehicle options...]: one flight, the vehicle exits when the mission is done
fly() {
  local plan=$1 tlog=$2 port
  shift 2
  port=$(free_port)
  mg sim-vehicle --connect "udpout:127.0.0.1:$port" --speedup 200 --tlog "$tlog" --exit-after-mission "$@" &
  local vehicle=$!
  trap 'kill "$vehicle" 2>/dev/null || true' EXIT
  mg upload "$plan" --connect "udpin://127.0.0.1:$port" --start --wait --timeout 120
  wait "$vehicle"
  trap - EXIT
}

scene=examples/paper_fig2.geojson
mg "$scene" --cell-size 50 --resolution 50 --speed 10 -o sitl_logs/paper50.plan
mg "$scene" --cell-size 50 --resolution 50 --speed 10 --firmware px4 -o sitl_logs/paper50_px4.plan

fly sitl_logs/paper50.plan sitl_logs/paper50_ardupilot.tlog --autopilot ardupilot
fly sitl_logs/paper50_px4.plan sitl_logs/paper50_px4_loss10.tlog --autopilot px4 --loss 0.1 --seed 1

for log in sitl_logs/paper50_ardupilot.tlog:sitl_logs/paper50.plan sitl_logs/paper50_px4_loss10.tlog:sitl_logs/paper50_px4.plan; do
  mg replay "${log%%:*}" --area "$scene" --plan "${log##*:}"
done

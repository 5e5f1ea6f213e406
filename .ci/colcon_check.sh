#!/usr/bin/env bash
# Builds marine_sim with colcon (from the venv) in a scratch workspace, checks the ROS install
# layout (console scripts where `ros2 run` looks, config and package.xml in share/), then
# starts the installed `simulator` for a few seconds and checks that it publishes odometry.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
venv="$repo/.venv"
ws=$(mktemp -d /tmp/marine_sim_ws.XXXXXX)
trap 'rm -rf "$ws"' EXIT
mkdir -p "$ws/src/marine_sim"
# a copy of the package as it would sit in a workspace (no venv, no build outputs)
(cd "$repo" && git ls-files -z --cached --others --exclude-standard | xargs -0 -I{} cp --parents {} "$ws/src/marine_sim/")
cd "$ws"
PATH="$venv/bin:$PATH" colcon build --event-handlers console_direct- >"$ws/build.log" 2>&1 \
  || { tail -n 40 "$ws/build.log"; echo "colcon build FAILED"; exit 1; }
fail=0
for script in marine-sim simulator allocator; do
  if [ -x "install/marine_sim/lib/marine_sim/$script" ]; then echo "ok: install/marine_sim/lib/marine_sim/$script"
  else echo "MISSING: install/marine_sim/lib/marine_sim/$script"; fail=1; fi
done
for f in share/marine_sim/config/uris.yaml share/marine_sim/package.xml \
         share/ament_index/resource_index/packages/marine_sim; do
  if [ -f "install/marine_sim/$f" ]; then echo "ok: install/marine_sim/$f"
  else echo "MISSING: install/marine_sim/$f"; fail=1; fi
done
[ "$fail" = 0 ] || exit 1

# what `ros2 run marine_sim simulator` executes, in the sourced workspace
set +u
# shellcheck disable=SC1091
source "$venv/bin/activate"
source install/setup.bash
set -u
export ROS_DOMAIN_ID=$(( (RANDOM % 200) + 10 ))
cd /tmp  # make sure the installed copy (not the source tree) is what runs
install_prefix="$ws/install/marine_sim"
"$install_prefix/lib/marine_sim/simulator" --ros-args -p vehicle:=uris -p real_time_factor:=1.0 >"$ws/sim.log" 2>&1 &
sim_pid=$!
status=0
python -m marine_sim.ros.smoke_check --topic odom --count 10 --timeout 90 || status=$?
# SIGTERM: a background job of a non-interactive shell starts with SIGINT ignored
kill -TERM "$sim_pid" 2>/dev/null || true
for _ in $(seq 50); do kill -0 "$sim_pid" 2>/dev/null || break; sleep 0.2; done
if kill -0 "$sim_pid" 2>/dev/null; then echo "simulator ignored SIGTERM for 10 s"; kill -KILL "$sim_pid"; status=1; fi
wait "$sim_pid" 2>/dev/null || true
if [ "$status" != 0 ]; then echo "installed simulator did not publish odometry:"; tail -n 30 "$ws/sim.log"; exit 1; fi
python - "$install_prefix" <<'PY'
import sys, marine_sim, marine_sim.vehicle.file as vf
prefix = sys.argv[1]
assert marine_sim.__file__.startswith(prefix), f"imported {marine_sim.__file__}, not the install"
assert str(vf.config_dir()).startswith(prefix), f"config from {vf.config_dir()}, not the install"
print("installed simulator published odometry; package and vehicle files from", prefix)
PY
echo "colcon check passed"

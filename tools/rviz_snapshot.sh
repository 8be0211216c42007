# `make rviz-snapshot`: the simulated harvest cycle with the SLAM nodes and rviz (config/harvest.rviz)
# under Xvfb; eyeinhand.ros.rviz_snapshot screenshots the display and checks that the SLAM cloud lies on
# the plant's projection in rviz's 3D view and nowhere else, and the world model's fruit on the fruit's
# (eyeinhand.slam.rviz_check). Writes OUT.png and OUT_regions.png (the expected regions outlined).
# Usage (inside the environment): bash tools/rviz_snapshot.sh [OUT.png] [TIMEOUT_S]
# Xvfb, both roslaunches and every node are stopped at the end, and on SIGTERM or SIGINT
# (tools/process_group.sh).
set -u
cd "$(dirname "$0")/.."
source tools/process_group.sh
out="${1:-out/rviz_snapshot.png}"
timeout_s="${2:-240}"
display=""
for n in $(seq 91 99); do [ -e "/tmp/.X$n-lock" ] || { display=":$n"; break; }; done
[ -n "$display" ] || { echo "rviz-snapshot: no free X display :91..:99" >&2; exit 2; }
port=$((11400 + RANDOM % 500))
export ROS_MASTER_URI="http://127.0.0.1:$port" ROS_HOSTNAME=127.0.0.1 DISPLAY="$display"
Xvfb "$display" -screen 0 1024x768x24 -nolisten tcp >/dev/null 2>&1 &
roslaunch -p "$port" eyeinhand harvest_sim.launch auto_start:=true >"$EYEINHAND_RUN/sim.log" 2>&1 &
python - <<'PY' &
import sys, time, rosgraph
deadline = time.time() + 60
while not rosgraph.is_master_online():
    if time.time() > deadline:
        sys.exit("rviz-snapshot: the master did not come up")
    time.sleep(0.5)
PY
wait $! || exit 1
roslaunch eyeinhand slam.launch rviz:=true >"$EYEINHAND_RUN/slam.log" 2>&1 &
python -m eyeinhand.ros.rviz_snapshot --out "$out" --timeout "$timeout_s" &
wait $! || { status=$?; tail -n 20 "$EYEINHAND_RUN"/*.log; exit "$status"; }
echo "rviz-snapshot: wrote $out"

# `make rviz-snapshot`: one simulated harvest cycle with the SLAM nodes and rviz under Xvfb; writes a PNG
# of the screen and checks that the robot and the SLAM cloud are drawn (eyeinhand.slam.rviz_check).
# Usage (inside the environment): bash tools/rviz_snapshot.sh [OUT.png] [TIMEOUT_S]
# Xvfb, both roslaunches and every node are stopped at the end, and on SIGTERM or SIGINT
# (tools/process_group.sh).
set -u
cd "$(dirname "$0")/.."
source tools/process_group.sh
out="${1:-out/rviz_snapshot.png}"
timeout_s="${2:-180}"
mkdir -p "$(dirname "$out")"
display=""
for n in $(seq 91 99); do [ -e "/tmp/.X$n-lock" ] || { display=":$n"; break; }; done
[ -n "$display" ] || { echo "rviz-snapshot: no free X display :91..:99" >&2; exit 2; }
port=$((11400 + RANDOM % 500))
export ROS_MASTER_URI="http://127.0.0.1:$port" ROS_HOSTNAME=127.0.0.1 DISPLAY="$display"
Xvfb "$display" -screen 0 1024x768x24 -nolisten tcp >/dev/null 2>&1 &
roslaunch -p "$port" eyeinhand harvest_sim.launch auto_start:=true >"$EYEINHAND_RUN/sim.log" 2>&1 &
python - "$timeout_s" <<'PY' &
import sys, time, rosgraph
deadline = time.time() + 60
while not rosgraph.is_master_online():
    if time.time() > deadline:
        sys.exit("rviz-snapshot: the master did not come up")
    time.sleep(0.5)
PY
wait $! || exit 1
roslaunch eyeinhand slam.launch rviz:=true >"$EYEINHAND_RUN/slam.log" 2>&1 &
python - "$timeout_s" <<'PY' &
import sys, threading, rospy
from sensor_msgs.msg import PointCloud2
done = threading.Event()
def on_cloud(msg):
    if msg.width >= 1500:
        done.set()
rospy.init_node("rviz_snapshot_wait", anonymous=True, disable_signals=True)
rospy.Subscriber("/slam_pointcloud", PointCloud2, on_cloud, queue_size=1)
if not done.wait(float(sys.argv[1])):
    sys.exit("rviz-snapshot: no SLAM cloud of >= 1500 points in time")
rospy.sleep(5.0)  # rviz draws at 15 Hz; give it a few frames after the cloud arrived
PY
wait $! || { tail -n 30 "$EYEINHAND_RUN"/*.log; exit 1; }
/usr/bin/import -window root "$out"
echo "rviz-snapshot: wrote $out"
python -m eyeinhand.slam.rviz_check "$out"

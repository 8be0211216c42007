# `make rviz-snapshot`: one simulated harvest cycle with the SLAM nodes and rviz under Xvfb; writes a PNG
# of the screen and checks that the robot and the SLAM cloud are drawn (eyeinhand.slam.rviz_check).
# Usage (inside the environment): bash tools/rviz_snapshot.sh [OUT.png] [TIMEOUT_S]
set -u
cd "$(dirname "$0")/.."
out="${1:-out/rviz_snapshot.png}"
timeout_s="${2:-180}"
mkdir -p "$(dirname "$out")"
display=""
for n in $(seq 91 99); do [ -e "/tmp/.X$n-lock" ] || { display=":$n"; break; }; done
[ -n "$display" ] || { echo "rviz-snapshot: no free X display :91..:99" >&2; exit 2; }
port=$((11400 + RANDOM % 500))
export ROS_MASTER_URI="http://127.0.0.1:$port" ROS_HOSTNAME=127.0.0.1 DISPLAY="$display"
pids=()
cleanup() { for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null; done; sleep 3;
            for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null; done; }
trap cleanup EXIT
Xvfb "$display" -screen 0 1024x768x24 -nolisten tcp >/dev/null 2>&1 & pids+=($!)
roslaunch -p "$port" eyeinhand harvest_sim.launch auto_start:=true >/tmp/rviz-snapshot-$$-sim.log 2>&1 & pids+=($!)
python - "$timeout_s" <<'PY' || exit 1
import sys, time, rosgraph
deadline = time.time() + 60
while not rosgraph.is_master_online():
    if time.time() > deadline:
        sys.exit("rviz-snapshot: the master did not come up")
    time.sleep(0.5)
PY
roslaunch eyeinhand slam.launch rviz:=true >/tmp/rviz-snapshot-$$-slam.log 2>&1 & pids+=($!)
python - "$timeout_s" <<'PY' || { tail -n 30 /tmp/rviz-snapshot-$$-*.log; exit 1; }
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
/usr/bin/import -window root "$out"
echo "rviz-snapshot: wrote $out"
python -m eyeinhand.slam.rviz_check "$out"

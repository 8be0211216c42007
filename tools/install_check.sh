#!/usr/bin/env bash
# make install-check: the catkin install space works on its own.
#   1. removes build/install and rebuilds it: `catkin_make install` of the workspace that make setup
#      builds (tools/setup.sh install), so no file of an earlier install can make it pass;
#   2. checks that no installed file names the source tree (only the install prefix and the venv);
#   3. in a clean environment (env -i: HOME and ROS_HOME in a temporary folder, PATH = the venv's
#      bin, for the Python packages that come from pip, and /usr/bin:/bin, then only
#      build/install/setup.bash sourced; run from that temporary folder) checks that eyeinhand,
#      its msg/srv, eyeinhand._visp, baxter_core_msgs and config/ all come from build/install, then
#      runs the demo (one harvest cycle: harvest_sim.launch and its start; it must report success)
#      and one rostest (default servo.test: the ViSP module, msg/srv, an installed .test).
# Usage: bash tools/install_check.sh [NAME.test]   (make install-check INSTALL_TEST=NAME.test)
# Run it under the rostest lock: flock /tmp/eih-rostest.lock make install-check
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
prefix=$root/build/install
venv_bin=$root/.venv/bin
test_file=${1:-servo.test}
say() { printf 'install-check [%3d s]: %s\n' "$SECONDS" "$*"; }
fail() { say "FAILED: $*" >&2; exit 1; }

rm -rf "$prefix"
bash "$root/tools/setup.sh" install
[[ -f $prefix/setup.bash ]] || fail "catkin_make install left no $prefix/setup.bash"

# installed files may name the install prefix (catkin's setup files) and the venv (shebangs), nothing else
leaks=$(grep -rhoI "$root/[^[:space:]\"':;]*" "$prefix" | grep -v -e "^$prefix" -e "^$root/\.venv/" | sort -u || true)
[[ -z $leaks ]] || fail "the install space names files of the source tree: $leaks"

tmp=$(mktemp -d /tmp/eyeinhand-install-check.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
clean() {  # run "$@" with only the install space sourced
  (cd "$tmp" && env -i HOME="$tmp" ROS_HOME="$tmp/ros" PATH="$venv_bin:/usr/bin:/bin" LANG=C.UTF-8 \
     bash -c 'source "$0/setup.bash" && exec "$@"' "$prefix" "$@")
}

where=$(clean python -c '
import baxter_core_msgs.msg, eyeinhand, eyeinhand._visp, eyeinhand.msg, eyeinhand.srv
from eyeinhand import config
for path in (eyeinhand.__file__, eyeinhand._visp.__file__, eyeinhand.msg.__file__, baxter_core_msgs.msg.__file__,
             config.CONFIG_DIR):
    print(path)
')
where+=$'\n'$(clean rospack find eyeinhand)
outside=$(grep -v "^$prefix/" <<< "$where" || true)
[[ -z $outside ]] || fail "not from the install space: $outside"
say "eyeinhand, its messages, _visp, baxter_core_msgs, config/ and rospack all resolve to $prefix"

say "demo: one harvest cycle from the install space"
clean timeout 480 rosrun eyeinhand eyeinhand demo || fail "the demo cycle did not succeed"

say "rostest eyeinhand $test_file from the install space"
clean bash "$root/tools/rostests.sh" "$test_file" || fail "rostest $test_file"
say "passed: install space $prefix ran the demo cycle and $test_file"

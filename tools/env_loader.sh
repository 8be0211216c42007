#!/bin/bash
# roslaunch's env-loader for eyeinhand on a remote machine (<machine env-loader=...>, as in
# launch/harvest_machines.launch): runs its arguments (roslaunch's child process) in eyeinhand's
# environment there: a source checkout's (scripts/eyeinhand exec: the venv and the devel space), or, as
# installed under <prefix>/share/eyeinhand/tools/, the install space's (<prefix>/setup.bash; the venv's
# bin must then be on PATH). roslaunch passes ROS_MASTER_URI. When neither ROS_IP nor ROS_HOSTNAME is
# set, ROS_IP becomes the address the ssh connection arrived at: the address by which the launching
# machine reached this one, so that its nodes advertise a URI the others reach.
root="$(cd "$(dirname "$0")/.." && pwd)"
if [ -z "${ROS_IP:-}" ] && [ -z "${ROS_HOSTNAME:-}" ] && [ -n "${SSH_CONNECTION:-}" ]; then
    read -r _ _ server_address _ <<<"$SSH_CONNECTION"
    export ROS_IP="$server_address"
fi
if [ -x "$root/scripts/eyeinhand" ]; then
    exec "$root/scripts/eyeinhand" exec "$@"
fi
source "$root/../../setup.bash" || exit 2
exec "$@"

# `make machines-ssh-check`: launch/harvest_machines.launch with its machines reached over ssh, on this one
# machine. A private sshd (Debian's openssh-server binary, unpacked into build/sshd by tools/setup.sh; SSHD=PATH for another) listens on 127.0.0.1 at a
# random port, in a mount namespace of its own (a tmpfs /run holding its privilege-separation directory,
# a copy of /etc/passwd with its unprivileged user bound over /etc/passwd there), with a host key and an
# authorized client key made here; nothing outside that namespace and a temporary folder changes.
# roslaunch starts machines at 127.x here without ssh unless the login differs (roslaunch.core.
# is_machine_local), so the launching roslaunch runs as LOGNAME=eyeinhand-launcher and the machines log
# in as the real user: every group then goes through ssh and tools/env_loader.sh.
# eyeinhand.ros.machines_check then asserts that every node runs in that ssh session (SSH_CONNECTION in
# its environment) with the env-loader's ROS_IP, and that one harvest cycle succeeds.
# Usage (inside the environment): bash tools/machines_ssh_check.sh [TIMEOUT_S]
set -u
cd "$(dirname "$0")/.."
source tools/process_group.sh
timeout_s="${1:-420}"
sshd=$(realpath -m "${SSHD:-build/sshd/usr/sbin/sshd}")   # sshd re-executes itself: an absolute path
[ -x "$sshd" ] || { echo "machines-ssh-check: no sshd at $sshd (make setup unpacks Debian's openssh-server there; or SSHD=PATH)" >&2; exit 2; }
dir="$EYEINHAND_RUN"
mkdir -p "$dir/home/.ssh" "$dir/ros"
ssh-keygen -q -t ed25519 -N "" -f "$dir/host_key" && ssh-keygen -q -t ed25519 -N "" -f "$dir/home/.ssh/id_ed25519" || exit 2
cp "$dir/home/.ssh/id_ed25519.pub" "$dir/authorized_keys"
ssh_port=$((20000 + RANDOM % 10000))
master_port=$((11400 + RANDOM % 500))
# the roslaunch pre-check looks the host up without the port, paramiko with it
printf '127.0.0.1 %s\n[127.0.0.1]:%s %s\n' "$(cut -d' ' -f1,2 "$dir/host_key.pub")" "$ssh_port" \
    "$(cut -d' ' -f1,2 "$dir/host_key.pub")" > "$dir/home/.ssh/known_hosts"
cat > "$dir/sshd_config" <<CONF
Port $ssh_port
ListenAddress 127.0.0.1
HostKey $dir/host_key
AuthorizedKeysFile $dir/authorized_keys
PidFile $dir/sshd.pid
UsePAM no
StrictModes no
PasswordAuthentication no
KbdInteractiveAuthentication no
PermitRootLogin prohibit-password
SetEnv EYEINHAND_RUN=$EYEINHAND_RUN
CONF
cp /etc/passwd "$dir/passwd"
grep -q '^sshd:' "$dir/passwd" || echo 'sshd:x:74:65534:sshd privilege separation:/run/sshd:/usr/sbin/nologin' >> "$dir/passwd"
unshare -m sh -c "mount -t tmpfs tmpfs /run && mkdir -m 755 /run/sshd && mount --bind '$dir/passwd' /etc/passwd \
    && exec '$sshd' -D -e -f '$dir/sshd_config'" > "$dir/sshd.log" 2>&1 &
export ROS_MASTER_URI="http://127.0.0.1:$master_port" ROS_HOSTNAME=127.0.0.1
HOME="$dir/home" ROS_HOME="$dir/ros" LOGNAME=eyeinhand-launcher USER=eyeinhand-launcher \
    roslaunch -p "$master_port" eyeinhand harvest_machines.launch robot_address:=127.0.0.1 vision_address:=127.0.0.1 \
    planning_address:=127.0.0.1 user:="$(id -un)" ssh_port:="$ssh_port" > "$dir/launch.log" 2>&1 &
python -m eyeinhand.ros.machines_check --timeout "$timeout_s" &
wait $! || { status=$?; tail -n 30 "$dir/sshd.log" "$dir/launch.log"; exit "$status"; }

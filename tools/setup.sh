#!/usr/bin/env bash
# make setup: install what is missing, then build. Idempotent; a second run with nothing missing
# touches no package registry. Usage: bash tools/setup.sh [TARGET...]: extra catkin_make targets,
# e.g. `install` (tools/install_check.sh) for the install space build/install.
#   1. Debian packages from tools/apt-packages.txt (apt-get update first, only when one is missing)
#   1b. Debian's openssh-server unpacked into build/sshd/ for machines-ssh-check (only when missing)
#   2. .venv from /usr/bin/python3 --system-site-packages, pip-installed from requirements.txt
#      (only when requirements.txt changed since the last install)
#   3. the catkin workspace build/ (eyeinhand + baxter_core_msgs), built with the venv's interpreter.
#      build/src/eyeinhand is a folder of links to the repository's top-level entries (all but build/
#      and dot-folders), not one link to the repository: a link back to the tree that holds build/
#      would make rostest/roslaunch (which follow links) walk in circles, and rosrun skips build/.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
say() { printf 'setup: %s\n' "$*"; }

# --- 1. Debian packages -------------------------------------------------------------------------
mapfile -t wanted < <(sed -e 's/#.*//' tools/apt-packages.txt | tr ' ' '\n' | sed '/^$/d')
missing=()
for pkg in "${wanted[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$pkg")
done
if ((${#missing[@]})); then
  sudo=""
  [[ $(id -u) -eq 0 ]] || sudo="sudo"
  say "installing ${#missing[@]} Debian package(s): ${missing[*]}"
  $sudo apt-get update -q
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# --- 1b. sshd for machines-ssh-check ------------------------------------------------------------
# Unpacked with dpkg -x, not installed: installing openssh-server would start a system ssh service on every
# interface, while the check runs its own sshd on 127.0.0.1 only, for the length of the check.
sshd_root=build/sshd
if [[ ! -x $sshd_root/usr/sbin/sshd ]]; then
  say "unpacking Debian's openssh-server into $sshd_root (for machines-ssh-check; not installed)"
  tmp=$(mktemp -d)
  fetch_sshd() { (cd "$tmp" && apt-get download -q -o APT::Sandbox::User="$(id -un)" openssh-server > /dev/null); }
  fetch_sshd || { apt-get update -q && fetch_sshd; }
  rm -rf "$sshd_root" && mkdir -p "$sshd_root"
  dpkg -x "$tmp"/openssh-server_*.deb "$sshd_root"
  rm -rf "$tmp"
fi

# --- 2. Python virtual environment ---------------------------------------------------------------
if [[ ! -x .venv/bin/python ]]; then
  say "creating .venv from /usr/bin/python3 (with system site packages, for Debian's ROS modules)"
  /usr/bin/python3 -m venv --system-site-packages .venv
fi
req_sum=$(sha256sum requirements.txt | cut -d' ' -f1)
if [[ "$(cat .venv/.requirements.sha256 2>/dev/null || true)" != "$req_sum" ]]; then
  say "installing Python requirements into .venv"
  .venv/bin/python -m pip install -q --disable-pip-version-check -r requirements.txt
  echo "$req_sum" > .venv/.requirements.sha256
fi

# --- 3. catkin workspace -------------------------------------------------------------------------
ws=build
pkg_src=$ws/src/eyeinhand
[[ -L $pkg_src ]] && rm -f "$pkg_src"   # layout of earlier versions: one link to the repository
mkdir -p "$pkg_src"
for entry in "$root"/*; do
  name=$(basename "$entry")
  [[ $name == "$ws" ]] || ln -sfn "$entry" "$pkg_src/$name"
done
for link in "$pkg_src"/*; do   # entries removed from the repository
  [[ -e $link ]] || rm -f "$link"
done
ln -sfn "$root/interfaces/baxter_core_msgs" $ws/src/baxter_core_msgs
say "building the catkin workspace in $ws/${*:+ (and: $*)}"
log=$ws/build.log
if ! PATH="$root/.venv/bin:$PATH" catkin_make -C $ws \
      -DPYTHON_EXECUTABLE="$root/.venv/bin/python" -DCATKIN_ENABLE_TESTING=ON \
      -DCMAKE_BUILD_TYPE=Release "$@" > "$log" 2>&1; then
  tail -n 40 "$log" >&2
  say "catkin build failed; the full log is $log" >&2
  exit 1
fi
say "done (run commands inside the environment with scripts/eyeinhand exec CMD)"

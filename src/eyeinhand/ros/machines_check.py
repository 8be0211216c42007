"""`make machines-ssh-check`'s checker (tools/machines_ssh_check.sh), against harvest_machines.launch started
with every machine reached over ssh.

Waits for every node of the launch file to register, reads each node's process environment (its pid
from the node's own getPid; the processes run on this machine): SSH_CONNECTION must be there (roslaunch
started it through an ssh session) and ROS_IP must be ``--ros-ip`` (tools/env_loader.sh set it from the
connection). Then runs one harvest cycle (:class:`CycleMonitor`) and needs success. One deadline for it
all. Prints one JSON line; exit 0 when all held, 1 when not.

    python -m eyeinhand.ros.machines_check [--timeout 420] [--ros-ip 127.0.0.1]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
import xmlrpc.client

import rosgraph
import roslaunch.config
import roslaunch.xmlloader
import rosnode
import rospy

from eyeinhand.config import PACKAGE_ROOT
from eyeinhand.ros.harvest_monitor import CycleMonitor

LAUNCH = PACKAGE_ROOT / "launch" / "harvest_machines.launch"


def launch_nodes() -> dict[str, str]:
    """Node name -> machine name of harvest_machines.launch, read with roslaunch's own loader."""
    config = roslaunch.config.ROSLaunchConfig()
    roslaunch.xmlloader.XmlLoader().load(str(LAUNCH), config, verbose=False)
    return {"/" + n.name: n.machine_name for n in config.nodes}


def process_environment(node: str) -> dict[str, str]:
    code, _, pid = xmlrpc.client.ServerProxy(rosnode.get_api_uri(rosgraph.Master("/machines_check"), node,
                                                                  skip_cache=True)).getPid("/machines_check")
    if code != 1:
        raise OSError(f"{node}: getPid failed")
    with open(f"/proc/{pid}/environ", "rb") as f:
        pairs = [item.split(b"=", 1) for item in f.read().split(b"\0") if b"=" in item]
    return {k.decode(): v.decode(errors="replace") for k, v in pairs}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description="check harvest_machines.launch started over ssh")
    parser.add_argument("--timeout", type=float, default=420.0, help="one deadline for everything, s")
    parser.add_argument("--ros-ip", default="127.0.0.1", help="the ROS_IP the env-loader must have set")
    args = parser.parse_args(argv)
    end = time.monotonic() + args.timeout
    nodes = launch_nodes()
    while not rosgraph.is_master_online():
        if time.monotonic() > end:
            print("machines-check: the master did not come up", file=sys.stderr)
            return 1
        time.sleep(0.5)
    while not set(nodes) <= set(rosnode.get_node_names()):
        if time.monotonic() > end:
            missing = sorted(set(nodes) - set(rosnode.get_node_names()))
            print(f"machines-check: nodes never registered: {', '.join(missing)}", file=sys.stderr)
            return 1
        time.sleep(0.5)
    # only now: roslaunch sets /use_sim_time before it starts the nodes, and rospy reads it once, here
    rospy.init_node("machines_check", anonymous=True, disable_signals=True)
    report: dict = {"nodes": {}}
    wrong = []
    for node, machine in sorted(nodes.items()):
        env = process_environment(node)
        report["nodes"][node] = {"machine": machine, "ssh_connection": env.get("SSH_CONNECTION"),
                                 "ros_ip": env.get("ROS_IP")}
        if not env.get("SSH_CONNECTION"):
            wrong.append(f"{node} was not started over ssh")
        if env.get("ROS_IP") != args.ros_ip:
            wrong.append(f"{node}: ROS_IP {env.get('ROS_IP')!r}, not {args.ros_ip}")
    left = max(end - time.monotonic(), 1.0)
    monitor = CycleMonitor()
    score, problem = monitor.run_cycle(ready_timeout_wall_s=left, cycle_timeout_wall_s=left)
    report["cycle"] = {k: score.get(k) for k in ("success", "lateral_error_mm", "cycle_time_s")} if score else None
    report["states"] = [[event.name, round(event.time_s, 3)] for event in monitor.states]
    report["now_s"] = round(monitor.now(), 3)
    if problem or not (score and score.get("success")):
        wrong.append(f"the harvest cycle did not succeed: {problem or score}")
    report["wrong"] = wrong
    report["ok"] = not wrong
    print(json.dumps(report))
    return 0 if not wrong else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

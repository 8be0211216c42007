"""launch/harvest_machines.launch, read with roslaunch's own loader: every node of the harvest on one of the
three machines (robot, vision, planning) at the addresses given, the env-loader in place; and the
env-loader's ROS_IP from the ssh connection."""
import os
import subprocess

import pytest
import roslaunch.config
import roslaunch.core
import roslaunch.xmlloader

from eyeinhand.config import PACKAGE_ROOT

LAUNCH = PACKAGE_ROOT / "launch" / "harvest_machines.launch"
ENV_LOADER = PACKAGE_ROOT / "tools" / "env_loader.sh"
SPLIT = {"baxter_sim": "robot", "robot_state_publisher": "robot", "robot_control_right_arm": "robot",
         "image_acquisition_node": "vision", "fruit_detection_node": "vision",
         "application_control_node": "planning", "visual_servo_control_node": "planning"}


def load(*args):
    config = roslaunch.config.ROSLaunchConfig()
    roslaunch.xmlloader.XmlLoader().load(str(LAUNCH), config, argv=list(args), verbose=False)
    return config


def test_every_node_runs_on_its_groups_machine_localhost_by_default():
    config = load()
    assert {n.name: n.machine_name for n in config.nodes} == SPLIT
    for name in ("robot", "vision", "planning"):
        machine = config.machines[name]
        assert machine.address == "localhost"
        assert roslaunch.core.is_machine_local(machine)
        assert os.path.realpath(machine.env_loader) == str(ENV_LOADER.resolve())
    assert os.access(ENV_LOADER, os.X_OK)


def test_addresses_user_and_port_reach_the_machines():
    config = load("vision_address:=192.0.2.7", "planning_address:=127.0.0.1", "user:=harvest", "ssh_port:=2222")
    vision, planning, robot = (config.machines[n] for n in ("vision", "planning", "robot"))
    assert (vision.address, vision.user, vision.ssh_port) == ("192.0.2.7", "harvest", 2222)
    assert planning.address == "127.0.0.1" and robot.address == "localhost"
    # roslaunch starts a group over ssh only when its machine is not this one (or the login differs)
    assert not roslaunch.core.is_machine_local(vision)
    assert not roslaunch.core.is_machine_local(planning)    # user harvest is not this process's user


def test_127_0_0_1_is_started_here_without_ssh():
    config = load("robot_address:=127.0.0.1", "vision_address:=127.0.0.1", "planning_address:=127.0.0.1")
    assert all(roslaunch.core.is_machine_local(config.machines[n]) for n in ("robot", "vision", "planning"))


def run_loader(**env):
    base = {k: v for k, v in os.environ.items() if k not in ("ROS_IP", "ROS_HOSTNAME", "SSH_CONNECTION")}
    out = subprocess.run([str(ENV_LOADER), "bash", "-c", 'echo "${ROS_IP:-}|${ROS_HOSTNAME:-}|$EYEINHAND_ENV"'],
                         env={**base, **env}, capture_output=True, text=True, timeout=60, check=True)
    return out.stdout.strip().split("|")


@pytest.mark.parametrize("env, ros_ip, hostname", [
    ({"SSH_CONNECTION": "192.0.2.1 50022 192.0.2.7 22"}, "192.0.2.7", ""),   # the address ssh arrived at
    ({"SSH_CONNECTION": "192.0.2.1 50022 192.0.2.7 22", "ROS_IP": "10.0.0.5"}, "10.0.0.5", ""),
    ({"SSH_CONNECTION": "192.0.2.1 50022 192.0.2.7 22", "ROS_HOSTNAME": "vision-pc"}, "", "vision-pc"),
    ({}, "", ""),
])
def test_the_env_loader_sets_ros_ip_from_the_ssh_connection_unless_given(env, ros_ip, hostname):
    got_ip, got_hostname, project = run_loader(**env)
    assert (got_ip, got_hostname) == (ros_ip, hostname)
    assert os.path.realpath(project) == str(PACKAGE_ROOT.resolve())     # ran inside the project environment

"""The eyeinhand command's frame: help, unknown subcommands, exec, and the not-set-up message."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

from eyeinhand import cli

ROOT = Path(__file__).resolve().parents[2]


def test_help_lists_subcommands(capsys):
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "exec" in out and "demo" in out


def test_no_subcommand_prints_usage_and_exits_2(capsys):
    assert cli.main([]) == 2
    assert "usage:" in capsys.readouterr().err


def test_unknown_subcommand_prints_usage_and_exits_2(capsys):
    assert cli.main(["frobnicate"]) == 2
    err = capsys.readouterr().err
    assert "usage:" in err and "frobnicate" in err


def test_script_unknown_subcommand_exits_2_from_another_directory(tmp_path):
    proc = subprocess.run([str(ROOT / "scripts" / "eyeinhand"), "frobnicate"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "usage:" in proc.stderr and "Traceback" not in proc.stderr


def test_exec_runs_inside_the_environment(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("EYEINHAND_ENV", "PYTHONPATH", "ROS_PACKAGE_PATH")}
    proc = subprocess.run(
        [str(ROOT / "scripts" / "eyeinhand"), "exec", "python", "-c",
         "import rospy, eyeinhand, baxter_core_msgs.msg, sys; print(sys.prefix)"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == str(ROOT / ".venv")


def test_exec_of_a_missing_program_is_one_line(tmp_path):
    proc = subprocess.run([str(ROOT / "scripts" / "eyeinhand"), "exec", "no-such-program-here"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1
    assert proc.stderr.strip().count("\n") == 0 and "no-such-program-here" in proc.stderr


def test_before_setup_it_says_to_run_make_setup(tmp_path):
    # a checkout without .venv and build/: copy just the script and package.xml (--help: harmless if it ran)
    (tmp_path / "scripts").mkdir()
    shutil.copy(ROOT / "scripts" / "eyeinhand", tmp_path / "scripts" / "eyeinhand")
    shutil.copy(ROOT / "package.xml", tmp_path / "package.xml")
    env = {k: v for k, v in os.environ.items() if k != "EYEINHAND_ENV"}
    proc = subprocess.run([sys.executable, str(tmp_path / "scripts" / "eyeinhand"), "--help"],
                          env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "make setup" in proc.stderr and "Traceback" not in proc.stderr


def test_an_installed_copy_runs_in_the_sourced_space(tmp_path):
    # catkin_install_python puts it in <prefix>/lib/eyeinhand/: no package.xml above, no venv to enter
    installed = tmp_path / "lib" / "eyeinhand" / "eyeinhand"
    installed.parent.mkdir(parents=True)
    shutil.copy(ROOT / "scripts" / "eyeinhand", installed)
    env = {k: v for k, v in os.environ.items() if k != "EYEINHAND_ENV"}
    proc = subprocess.run([sys.executable, str(installed), "--help"], env=env, capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0 and "subcommands:" in proc.stdout
    env.pop("PYTHONPATH", None)  # not sourced: eyeinhand is not importable
    proc = subprocess.run([sys.executable, str(installed), "--help"], env=env, capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 1 and "source the setup.bash" in proc.stderr and "Traceback" not in proc.stderr

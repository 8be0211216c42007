# eyeinhand: the two front-door commands are `make demo` and `make test`.
# Every target runs `make setup` first (idempotent: installs only what is missing).
SHELL := /bin/bash
EIH := scripts/eyeinhand

.PHONY: setup demo test bench soak lint unit integration install-check clean rviz-snapshot machines-ssh-check

setup:
	@bash tools/setup.sh

demo: setup
	$(EIH) demo

# Lint, then ROS-free unit tests (plain pytest, no master), then rostest integration tests, then several machines
# over ssh (machines-ssh-check), then the install space on its own (install-check).
test: setup
	@$(MAKE) --no-print-directory lint
	@$(MAKE) --no-print-directory unit
	@$(MAKE) --no-print-directory integration
	@$(MAKE) --no-print-directory machines-ssh-check
	@$(MAKE) --no-print-directory install-check

# The quantitative study: report.md, plots, bench.json, results.json and the trial bags in bench/out/;
# all but the bags are copied to docs/results/ (tracked) and the README's results table is
# regenerated from docs/results/bench.json. `make bench BENCH_ARGS=--quick` for the short run.
bench: setup
	$(EIH) bench $(BENCH_ARGS)
	mkdir -p docs/results && cp bench/out/report.md bench/out/bench.json bench/out/results.json bench/out/*.png docs/results/
	$(EIH) exec python tools/readme_results.py docs/results/bench.json README.md

# Leaks and stuck states over hours (not part of `make test`): config/soak.yaml's cycles in one launch and
# back-to-back `eyeinhand harvest` runs -> bench/out/soak/report.md. `make soak SOAK_ARGS="--cycles 3 --runs 2"`
# for a short check.
soak: setup
	$(EIH) exec python bench/soak.py $(SOAK_ARGS)

lint:
	$(EIH) exec catkin_lint -W2 --offline . interfaces/baxter_core_msgs
	$(EIH) exec ruff check .

unit:
	$(EIH) exec python -m pytest -q test/unit

integration:
	$(EIH) exec bash tools/rostests.sh

# catkin_make install into build/install, then the demo cycle and one rostest with only that install
# space sourced (env -i): tools/install_check.sh, which runs tools/setup.sh itself. INSTALL_TEST=NAME.test
# picks the rostest.
install-check:
	bash tools/install_check.sh $(INSTALL_TEST)

# One simulated harvest cycle with SLAM, the world model and rviz under Xvfb -> $(RVIZ_PNG): the SLAM cloud must lie
# on the plant's projection in the 3D view and nowhere else, the world model's fruit on the fruit's (tools/rviz_snapshot.sh).
RVIZ_PNG ?= out/rviz_snapshot.png
rviz-snapshot: setup
	$(EIH) exec bash tools/rviz_snapshot.sh $(RVIZ_PNG)

# launch/harvest_machines.launch with every machine reached over ssh (a private sshd on 127.0.0.1): every node
# started in an ssh session with the env-loader's ROS_IP, and one harvest cycle succeeds (tools/machines_ssh_check.sh).
# Part of `make test`. The sshd is Debian's openssh-server, unpacked into build/sshd by tools/setup.sh (not installed:
# that would also start a system ssh service), or SSHD=PATH.
machines-ssh-check: setup
	$(EIH) exec bash tools/machines_ssh_check.sh

clean:
	rm -rf build

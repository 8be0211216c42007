# Sourced by the launchers under tools/ that start ROS. Every process they start carries
# EYEINHAND_RUN=<a fresh folder> in its environment (eyeinhand.processes), so on SIGTERM, SIGINT or
# SIGHUP, and at the end of the script, all of them are stopped (SIGINT, SIGKILL after 6 s) and the
# folder is removed, within 10 s; a signal's exit status is 128 + its number. Start each long command
# as `cmd & wait $!`: bash runs a trap only once its foreground command has finished. Logs can go
# to "$EYEINHAND_RUN".
set -m  # background jobs in their own process groups, and not deaf to SIGINT
EYEINHAND_RUN=$(mktemp -d /tmp/eyeinhand-tools-XXXXXX)
export EYEINHAND_RUN
group_stop() { python -m eyeinhand.processes stop "$EYEINHAND_RUN" 6; rm -rf "$EYEINHAND_RUN"; }
trap group_stop EXIT
trap 'exit 143' TERM
trap 'exit 130' INT
trap 'exit 129' HUP

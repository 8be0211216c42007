# Run every rostest in test/integration (each .test sets its own time-limit); fail if any fails.
# Usage (inside the environment): bash tools/rostests.sh [NAME.test ...]
# rostest finds each .test through the sourced space (devel or install), not through the working folder.
# SIGTERM or SIGINT stops the running rostest with its master and nodes (tools/process_group.sh).
set -u
source "$(dirname "$0")/process_group.sh"
tests=("$@")
((${#tests[@]})) || mapfile -t tests < <(cd "$(dirname "$0")/../test/integration" && ls -1 ./*.test | sed 's|^\./||')
failed=()
for t in "${tests[@]}"; do
  printf '== rostest %s\n' "$t"
  # rostest's exit status alone is not enough: some failures (e.g. a test node that dies) exit 0
  log="$EYEINHAND_RUN/$t.log"
  rostest --text eyeinhand "$t" > "$log" 2>&1 &
  wait $!
  rc=$?
  if ((rc != 0)) || ! grep -q 'RESULT: SUCCESS' "$log" \
     || grep -qE 'RESULT: FAIL|ERRORS: [1-9]|FAILURES: [1-9]' "$log"; then
    tail -n 40 "$log"
    failed+=("$t")
  else
    grep -E 'RESULT|TESTS:' "$log" | sed 's/\x1b\[[0-9;]*m//g'
  fi
done
if ((${#failed[@]})); then
  printf 'rostest: %d of %d failed: %s\n' "${#failed[@]}" "${#tests[@]}" "${failed[*]}" >&2
  exit 1
fi
printf 'rostest: all %d passed\n' "${#tests[@]}"

# Run every rostest in test/integration (each .test sets its own time-limit); fail if any fails.
# Usage (inside the environment): bash tools/rostests.sh [NAME.test ...]
# rostest finds each .test through the sourced space (devel or install), not through the working folder.
set -u
tests=("$@")
((${#tests[@]})) || mapfile -t tests < <(cd "$(dirname "$0")/../test/integration" && ls -1 ./*.test | sed 's|^\./||')
failed=()
for t in "${tests[@]}"; do
  printf '== rostest %s\n' "$t"
  # rostest's exit status alone is not enough: some failures (e.g. a test node that dies) exit 0
  if ! rostest --text eyeinhand "$t" > "/tmp/rostest-$$-$t.log" 2>&1 \
     || ! grep -q 'RESULT: SUCCESS' "/tmp/rostest-$$-$t.log" \
     || grep -qE 'RESULT: FAIL|ERRORS: [1-9]|FAILURES: [1-9]' "/tmp/rostest-$$-$t.log"; then
    tail -n 40 "/tmp/rostest-$$-$t.log"
    failed+=("$t")
  else
    grep -E 'RESULT|TESTS:' "/tmp/rostest-$$-$t.log" | sed 's/\x1b\[[0-9;]*m//g'
  fi
  rm -f "/tmp/rostest-$$-$t.log"
done
if ((${#failed[@]})); then
  printf 'rostest: %d of %d failed: %s\n' "${#failed[@]}" "${#tests[@]}" "${failed[*]}" >&2
  exit 1
fi
printf 'rostest: all %d passed\n' "${#tests[@]}"

#!/usr/bin/env bash
# Runs every test program given on the command line and ends with the one
# summary line "N passed, N failed, N skipped". A program ends with
# "RESULT NAME PASSED FAILED [SKIPPED]"; a skip is never counted as passed.
# Exit status is non-zero when any test failed or any program died without
# its RESULT line.
set -u
passed=0
failed=0
skipped=0
status=0
for program in "$@"; do
    name=$(basename "$program")
    echo "== $name"
    log=$(mktemp)
    "$program" 2>&1 | tee "$log"
    result=$(grep -E '^RESULT ' "$log" | tail -n 1)
    if [ -z "$result" ]; then
        echo "!! $name ended without a RESULT line"
        failed=$((failed + 1))
        status=1
    else
        read -r _ _ p f s _ <<<"$result"
        passed=$((passed + p))
        failed=$((failed + f))
        skipped=$((skipped + ${s:-0}))
        [ "$f" -eq 0 ] || status=1
    fi
    rm -f "$log"
done
echo "$passed passed, $failed failed, $skipped skipped"
exit $status

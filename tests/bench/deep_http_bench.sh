#!/usr/bin/env bash
# deep_http_bench: a leaf query on a chain of 100,000 bones (each the parent
# of the next: the hierarchy that made walks quadratic) over HTTP, against a
# real dsond, as a client meets it: the first query after the PUT compiles
# the rig in a reader thread, later ones evaluate it. Run twice, with the
# default --heap-keep-bytes and with 0 (the C library's own settings), so
# that the line says what keeping freed memory is worth, in the same run.
# `make bench` runs it after http_bench.sh; by hand, from the repository root:
#
#   tests/bench/deep_http_bench.sh     (DSOND_BIN=build/dsond, BENCH_KEEP=1
#                                       keeps the work folder)
#
# Prints, per setting, the first query's wall time (curl) and the daemon's
# CPU time for it (/proc), then the median of the next ten, and the two
# settings' times as ratios. The target is the issue's: a leaf query well
# under a second (PASS below 1 s). Prints; asserts nothing; fails only
# when it cannot measure.
set -u
cd "$(dirname "$0")/../.." || exit 1

bench_name=deep_http_bench
. tests/bench/bench_lib.sh

bones=100000
python3 - "$work/chain.dsf" "$bones" <<'EOF' || die "cannot write the chain"
import sys
path, count = sys.argv[1], int(sys.argv[2])
with open(path, "w") as out:
    out.write('{"file_version":"0.6.0.0","asset_info":{"id":"/data/bench/Chain.dsf"},"node_library":[')
    for i in range(count):
        parent = f',"parent":"#n{i - 1}"' if i else ""
        kind = "figure" if i == 0 else "bone"
        out.write(("," if i else "") + f'{{"id":"n{i}","type":"{kind}"{parent},'
                  f'"translation":[{{"id":"x","value":{i % 7 + 1}}}]}}')
    out.write("]}")
EOF

# cpu_ms: the daemon's user + system time so far, in milliseconds.
cpu_ms() {
    awk -v hz="$(getconf CLK_TCK)" '{ printf "%.0f", ($14 + $15) * 1000 / hz }' "/proc/$server_pid/stat"
}

leaf="/v1/transforms?node=/data/bench/Chain.dsf%23n$((bones - 1))&n1%3Frotation/z=10"
echo "a chain of $bones bones ($(du -k "$work/chain.dsf" | cut -f1) KiB of JSON), --threads 2, $(nproc) CPUs:"
for keep in default 0; do
    rm -f "$work"/db.sqlite*
    args=(--db "$work/db.sqlite" --threads 2)
    [ "$keep" = default ] || args+=(--heap-keep-bytes "$keep")
    bench_start "${args[@]}"
    status=$(curl -s -o "$work/put.json" -w '%{http_code}' -T "$work/chain.dsf" "$base/v1/files/data/bench/Chain.dsf")
    [ "$status" = 201 ] || die "PUT answered $status: $(head -c 300 "$work/put.json")"
    before=$(cpu_ms)
    first=$(curl -s -o "$work/answer.json" -w '%{http_code} %{time_total}' "$base$leaf")
    after=$(cpu_ms)
    [ "${first%% *}" = 200 ] || die "the leaf query answered ${first%% *}: $(head -c 300 "$work/answer.json")"
    later=$(for _ in $(seq 1 10); do curl -s -o /dev/null -w '%{time_total}\n' "$base$leaf"; done | sort -n | sed -n 5p)
    rss=$(awk '/VmRSS/ { printf "%.0f", $2 / 1024 }' "/proc/$server_pid/status")
    verdict=$(awk -v s="${first#* }" 'BEGIN { print (s < 1.0 ? "PASS" : "MISS") }')
    printf '  --heap-keep-bytes %-7s first leaf query %.3f s (daemon CPU %.3f s), later %.3f s (median of 10), VmRSS %s MiB   < 1 s: %s\n' \
        "$keep" "${first#* }" "$(awk -v ms=$((after - before)) 'BEGIN { print ms / 1000 }')" "$later" "$rss" "$verdict"
    eval "first_$keep=${first#* } later_$keep=$later"
    bench_stop
done
# The two settings against each other, measured in this run.
awk -v f="$first_default" -v f0="$first_0" -v l="$later_default" -v l0="$later_0" 'BEGIN {
    printf "  kept against handed back (0): first query %.2fx the time, later ones %.2fx\n", f / f0, l / l0 }'

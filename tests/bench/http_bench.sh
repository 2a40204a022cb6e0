#!/usr/bin/env bash
# http_bench: transform queries over HTTP against a real dsond, measured with
# wrk, each as a ratio to GET /healthz measured in the same run (so that the
# figures compare across machines). `make bench` runs it after the core
# benchmarks; by hand, from the repository root:
#
#   tests/bench/http_bench.sh          (DSOND_BIN=build/dsond, BENCH_SECONDS=10,
#                                       BENCH_ROUNDS=3, BENCH_KEEP=1 keeps the
#                                       work folder)
#
# It starts dsond on a free port with a fresh cache and --threads 2, uploads
# the demo files (deploy/demo) and the generated ones (gen_rig_figure.py: a
# 170-bone figure A; the same figure B with 3,000 modifiers and 20,000
# formulas; a 500-entry pose preset) with PUT, and prints one line per figure:
#
#   (i)    one node of the demo figure with two channel keys      >= 75 % of /healthz
#   (ii)   figure A whole, 10 channel keys                         >= 30 %
#   (iii)  figure A whole, the 500-key pose preset (pose=)         >= 25 %
#   p99    of (i)-(iii) at -c8 (wrk --latency)                     <= 5 ms
#   (iv)   figure B whole, 10 dials (MODIFIER?value=0.5): time
#          per query against (ii), the same bones without modifiers <= 2x
#   (v)    figure B's rig build: the first query after a PUT of its
#          biggest morph file (median of 5, curl time_total)       < 150 ms
#
# and, after (iii), the CPU time dsond and wrk each spent per request of
# /healthz and of (i)-(iii): where two cores are shared, the client's share
# of a 110 KB answer bounds the ratio whatever the daemon does.
#
# (i)-(iii) are measured in BENCH_ROUNDS rounds of /healthz, (i), (ii),
# (iii), /healthz: a round's ratio divides by the mean of the /healthz runs
# on either side of it, and a line gives the median round and the range.
#
# Each line ends in PASS or MISS against its target. A query that does not
# answer 200, or answers with unmatched keys, is a MISS that says so and is
# not timed. Timings never fail the script (benchmarks print, tests assert);
# it fails only when it cannot measure: no wrk, dsond does not start or dies,
# an upload is refused.
set -u
cd "$(dirname "$0")/../.." || exit 1

bench_name=http_bench
. tests/bench/bench_lib.sh
seconds=${BENCH_SECONDS:-10}

command -v wrk >/dev/null 2>&1 || die "wrk is not installed (make bench installs it: apt-get install wrk)"

# ---------------------------------------------------------------- the files
python3 tests/bench/gen_rig_figure.py "$work/gen" || die "gen_rig_figure.py failed"
# manifest VAR EXPRESSION: a value of gen/manifest.json (m) as a shell word.
manifest() {
    python3 - "$work/gen/manifest.json" "$1" <<'EOF'
import json, sys, urllib.parse
m = json.load(open(sys.argv[1]))
q = lambda s: urllib.parse.quote(s, safe="/")
keys = lambda d: "&".join(f"{q(k)}={v}" for k, v in d.items())
print(eval(sys.argv[2]))
EOF
}

# ---------------------------------------------------------------- the server
bench_start --db "$work/db.sqlite" --threads 2

alive() { kill -0 "$server_pid" 2>/dev/null || die "dsond died"; }

# put CONTENT_PATH FILE: PUT FILE at its content path; sets put_ms and
# put_status (created, replaced, unchanged).
put() {
    local url out
    url="$base/v1/files$(python3 -c 'import sys, urllib.parse; print(urllib.parse.quote(sys.argv[1], safe="/"))' "$1")"
    out=$(curl -s -o "$work/put.json" -w '%{http_code} %{time_total}' -T "$2" "$url") || die "PUT $1: curl failed"
    case ${out%% *} in
    200 | 201) ;;
    *) die "PUT $1 answered ${out%% *}: $(head -c 400 "$work/put.json")" ;;
    esac
    put_ms=$(awk -v s="${out#* }" 'BEGIN { printf "%.0f", s * 1000 }')
    put_status=$(python3 -c 'import json, sys; print(json.load(open(sys.argv[1])).get("status"))' "$work/put.json")
}

for demo in /data/dsond/Demo/DemoFigure.dsf:deploy/demo/DemoFigure.dsf \
            /data/dsond/Demo/Morphs/DemoMorphs.dsf:deploy/demo/DemoMorphs.dsf \
            /Scenes/dsond/DemoScene.duf:deploy/demo/DemoScene.duf \
            /Presets/dsond/DemoWave.duf:deploy/demo/DemoWave.duf; do
    [ -f "${demo#*:}" ] || continue
    put "${demo%%:*}" "${demo#*:}"
done
echo "dsond at $base (--threads 2), wrk -t2 -c64 -d${seconds}s, $(nproc) CPUs; uploads:"
manifest '"\n".join(" ".join((f["content_path"], f["file"], str(f["bytes"]))) for f in m["files"])' >"$work/files"
while IFS=' ' read -r path file bytes; do
    put "$path" "$work/gen/$file"
    printf '  %-56s %6.2f MB  %5s ms  %s\n' "$path" "$(awk -v b="$bytes" 'BEGIN { print b / 1e6 }')" "$put_ms" "$put_status"
done <"$work/files"
echo "  $(manifest '", ".join(f"{v} {k}" for k, v in m["counts"].items())')"
alive

# ---------------------------------------------------------------- measuring
figure_a=$(manifest 'q(m["figure_a"]).replace("#", "%23")')
figure_b=$(manifest 'q(m["figure_b"]).replace("#", "%23")')
pose=$(manifest 'q(m["pose"])')
cold_path=$(manifest 'm["cold_file"]')
cold_file=$(manifest '[f["file"] for f in m["files"] if f["content_path"] == m["cold_file"]][0]')
url_i="/v1/transforms?node=/data/dsond/Demo/DemoFigure.dsf%23l_hand&l_upperarm%3Frotation/z=45&l_forearm%3Frotation/y=-90"
url_ii="/v1/transforms?figure=$figure_a&$(manifest 'keys(m["bone_keys"])')"
url_iii="/v1/transforms?figure=$figure_a&pose=$pose"
url_iv="/v1/transforms?figure=$figure_b&$(manifest 'keys(m["dial_keys"])')"

# probe URL: empty when URL answers 200 with every key matched, else why not.
probe() {
    local status
    status=$(curl -s -o "$work/probe.json" -w '%{http_code}' "$base$1")
    python3 - "$status" "$work/probe.json" <<'EOF'
import json, sys
status, path = sys.argv[1], sys.argv[2]
try:
    body = json.load(open(path))
except Exception:
    body = {}
if status != "200":
    print(f"answers {status} {body.get('code', '')}".rstrip())
elif body.get("unmatched"):
    print(f"{len(body['unmatched'])} keys unmatched ({body['unmatched'][0]}, ...)")
EOF
}

# wrk_run CONNECTIONS URL [--latency]: sets rate (req/s), p99 (ms), and
# wrk_note (non-2xx answers, socket errors).
# Also sets daemon_us and wrk_us: the CPU time (user + system) dsond and
# wrk each spent per request, read from /proc and from bash's `times`, so
# that a ratio can be told apart into the daemon's work and the client's.
ticks=$(getconf CLK_TCK 2>/dev/null || echo 100)
daemon_ticks() { awk '{ print $14 + $15 }' "/proc/$server_pid/stat" 2>/dev/null || echo 0; }
# `times` must run in this shell (a subshell's children are not wrk), so
# its report goes through a file.
children_seconds() {
    times >"$work/times"
    awk 'NR == 2 { gsub(/[ms]/, " "); print $1 * 60 + $2 + $3 * 60 + $4 }' "$work/times"
}
wrk_run() {
    local c=$1 url=$2 out before_daemon before_children
    shift 2
    before_daemon=$(daemon_ticks)
    children_seconds >"$work/children_before"
    before_children=$(cat "$work/children_before")
    out=$(wrk -t2 -c"$c" -d"${seconds}s" --timeout 10s "$@" "$base$url" 2>&1)
    local spent_daemon=$(($(daemon_ticks) - before_daemon)) spent_children
    children_seconds >"$work/children_after"
    spent_children=$(awk -v a="$(cat "$work/children_after")" -v b="$before_children" 'BEGIN { print a - b }')
    alive
    rate=$(awk '/^Requests\/sec:/ { print $2 }' <<<"$out")
    p99=$(awk '$1 == "99%" { v = $2; u = v; sub(/[0-9.]+/, "", u); sub(/[a-z]+$/, "", v);
                             f = u == "us" ? 0.001 : u == "s" ? 1000 : u == "m" ? 60000 : 1; printf "%.2f", v * f }' <<<"$out")
    wrk_note=$(awk '/Non-2xx|Socket errors/ { sub(/^ +/, ""); printf "%s%s", sep, $0; sep = "; " }' <<<"$out")
    [ -n "$rate" ] || die "wrk gave no rate for $url: $out"
    local requests
    requests=$(awk '/requests in/ { print $1 }' <<<"$out")
    daemon_us=$(awk -v t="$spent_daemon" -v k="$ticks" -v n="$requests" 'BEGIN { printf "%.0f", (n > 0 ? t / k * 1e6 / n : 0) }')
    wrk_us=$(awk -v s="$spent_children" -v n="$requests" 'BEGIN { printf "%.0f", (n > 0 ? s * 1e6 / n : 0) }')
}

verdict() { if [ "$1" = 1 ]; then echo PASS; else echo MISS; fi; }

declare -A rates skip notes query_rate
declare -A cpu
for q in i ii iii; do
    var="url_$q"
    skip[$q]=$(probe "${!var}")
done

# The rounds: /healthz, then (i) to (iii), BENCH_ROUNDS times (default 3).
# Each query's ratio in a round is its rate over the mean of the /healthz
# rates measured just before and just after it in the same run; a line
# gives the median of the rounds' ratios and their range. On a shared
# machine one pair of 10-second runs can land 10 points apart: the median
# of pairs taken side by side is the figure, the range says how much to
# trust it.
rounds=${BENCH_ROUNDS:-3}
healthz_rates=()
declare -A ratios
for ((round = 1; round <= rounds; round++)); do
    wrk_run 64 /healthz
    healthz_rates+=("$rate")
    cpu[healthz]="$daemon_us $wrk_us"
    before=$rate
    for q in i ii iii; do
        [ -n "${skip[$q]}" ] && continue
        var="url_$q"
        wrk_run 64 "${!var}"
        rates[$q]="${rates[$q]:-} $rate"
        notes[$q]=$wrk_note
        cpu[$q]="$daemon_us $wrk_us"
        query_rate[$q]=$rate
    done
    wrk_run 64 /healthz
    healthz_rates+=("$rate")
    for q in i ii iii; do
        [ -n "${skip[$q]}" ] && continue
        ratios[$q]="${ratios[$q]:-} $(awk -v r="${query_rate[$q]}" -v a="$before" -v b="$rate" 'BEGIN { printf "%.2f", 200 * r / (a + b) }')"
    done
done
healthz=$(printf '%s\n' "${healthz_rates[@]}" | sort -n | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }')
printf '%-48s %9.0f req/s (median of %d runs: %s)%s\n' "GET /healthz -c64" "$healthz" "${#healthz_rates[@]}" \
    "$(printf '%.0f ' "${healthz_rates[@]}" | sed 's/ $//')" "${wrk_note:+  ($wrk_note)}"

# median WORDS: the median of a list of numbers (the lower middle one).
median() { printf '%s\n' $1 | sort -n | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }'; }
# ratio_line NAME LABEL TARGET_PCT: one ratio line from ratios[NAME].
ratio_line() {
    local name=$1 label=$2 target=$3
    if [ -n "${skip[$name]}" ]; then
        printf '%-48s %s  target >= %s %%  MISS\n' "($name) $label" "not measured: ${skip[$name]}" "$target"
        return
    fi
    local pct ok low high
    pct=$(median "${ratios[$name]}")
    low=$(printf '%s\n' ${ratios[$name]} | sort -n | head -1)
    high=$(printf '%s\n' ${ratios[$name]} | sort -n | tail -1)
    ok=$(awk -v p="$pct" -v t="$target" 'BEGIN { print (p >= t) ? 1 : 0 }')
    printf '%-48s %6.1f %% of /healthz (rounds %s-%s %%, %8.0f req/s)  target >= %s %%  %s%s\n' "($name) $label" \
        "$pct" "$low" "$high" "$(median "${rates[$name]}")" "$target" "$(verdict "$ok")" \
        "${notes[$name]:+  (${notes[$name]})}"
}
ratio_line i "demo node l_hand, 2 keys" 75
ratio_line ii "170-bone figure, 10 keys" 30
ratio_line iii "170-bone figure, 500-key pose" 25
# Where the CPU went: on a machine where wrk and dsond share the cores, a
# ratio is about (dsond + wrk per /healthz) / (dsond + wrk per query).
line="CPU per request, dsond + wrk (us):"
for q in healthz i ii iii; do
    [ -n "${cpu[$q]:-}" ] || continue
    read -r d w <<<"${cpu[$q]}"
    line="$line  $q $d + $w"
done
echo "$line"

for q in i ii iii; do
    if [ -n "${skip[$q]}" ]; then
        printf '%-48s %s  target <= 5 ms  MISS\n' "p99 ($q) -c8" "not measured: ${skip[$q]}"
        continue
    fi
    var="url_$q"
    wrk_run 8 "${!var}" --latency
    ok=$(awk -v p="$p99" 'BEGIN { print (p != "" && p <= 5) ? 1 : 0 }')
    printf '%-48s %6.2f ms (%8.0f req/s)  target <= 5 ms  %s%s\n' "p99 ($q) -c8" "${p99:-?}" "$rate" \
        "$(verdict "$ok")" "${wrk_note:+  ($wrk_note)}"
done

# (iv): time per query of figure B with 10 dials against (ii). Timed only
# when the dials move bones: keys that match but change nothing would time
# a rig that is not there.
why=$(probe "$url_iv")
if [ -z "$why" ]; then
    cp "$work/probe.json" "$work/dials.json"
    why=$(probe "/v1/transforms?figure=$figure_b")
    if [ -z "$why" ] && ! python3 - "$work/probe.json" "$work/dials.json" <<'EOF'; then
import json, sys
rest, dials = (json.load(open(p))["nodes"] for p in sys.argv[1:])
sys.exit(0 if [n["matrix"] for n in rest] != [n["matrix"] for n in dials] else 1)
EOF
        why="the 10 dials move no bone (formulas not evaluated)"
    fi
fi
label="(iv) 3,000 modifiers, 20,000 formulas, 10 dials"
if [ -n "$why" ]; then
    printf '%-48s %s  target <= 2x  MISS\n' "$label" "not measured: $why"
elif [ -n "${skip[ii]}" ]; then
    printf '%-48s %s  target <= 2x  MISS\n' "$label" "not measured: (ii) was not"
else
    wrk_run 64 "$url_iv"
    times=$(awk -v a="$(median "${rates[ii]}")" -v b="$rate" 'BEGIN { printf "%.2f", a / b }')
    ok=$(awk -v t="$times" 'BEGIN { print (t <= 2) ? 1 : 0 }')
    printf '%-48s %6.2fx the time of (ii) (%8.0f req/s, %.1f %% of /healthz)  target <= 2x  %s%s\n' "$label" \
        "$times" "$rate" "$(awk -v r="$rate" -v h="$healthz" 'BEGIN { print 100 * r / h }')" "$(verdict "$ok")" \
        "${wrk_note:+  ($wrk_note)}"
fi

# (v): the first query after a PUT of the morph file (a byte more each time,
# so that each PUT replaces the file), median of 5; then one warm query.
label="(v) rig build: first query after a PUT"
if [ -n "$why" ]; then
    printf '%-48s %s  target < 150 ms  MISS\n' "$label" "not measured: $why"
else
    colds=()
    puts=()
    for r in 1 2 3 4 5; do
        { cat "$work/gen/$cold_file"; printf '%*s' "$r" ''; } >"$work/cold.dsf"
        put "$cold_path" "$work/cold.dsf"
        [ "$put_status" = replaced ] || die "PUT $r of $cold_path was $put_status, not replaced"
        puts+=("$put_ms")
        t=$(curl -s -o "$work/cold.json" -w '%{http_code} %{time_total}' "$base$url_iv")
        [ "${t%% *}" = 200 ] || die "the query after PUT $r answered ${t%% *}: $(head -c 300 "$work/cold.json")"
        colds+=("$(awk -v s="${t#* }" 'BEGIN { printf "%.1f", s * 1000 }')")
        alive
    done
    warm=$(curl -s -o /dev/null -w '%{time_total}' "$base$url_iv")
    median=$(printf '%s\n' "${colds[@]}" | sort -n | sed -n 3p)
    put_median=$(printf '%s\n' "${puts[@]}" | sort -n | sed -n 3p)
    ok=$(awk -v m="$median" 'BEGIN { print (m < 150) ? 1 : 0 }')
    printf '%-48s %6.1f ms median (%s; warm %.1f ms; PUT %s ms)  target < 150 ms  %s\n' "$label" "$median" \
        "$(IFS=' '; echo "${colds[*]}")" "$(awk -v s="$warm" 'BEGIN { print s * 1000 }')" "$put_median" \
        "$(verdict "$ok")"
fi
alive
exit 0

# bench_lib.sh: what the HTTP benchmarks share, sourced after they set
# `bench_name` (for messages): a work folder, the dsond they start and stop,
# and dying with the daemon's last log lines. Sets `bin` (DSOND_BIN, else
# build/dsond), `work`, and, once bench_start has run, `server_pid` and
# `base` (http://127.0.0.1:PORT). BENCH_KEEP=1 keeps the work folder.

bin=${DSOND_BIN:-build/dsond}
work=$(mktemp -d "${TMPDIR:-/tmp}/dsond-$bench_name.XXXXXX")
server_pid=""
base=""

die() {
    echo "$bench_name: $*" >&2
    [ -s "$work/log" ] && tail -n 20 "$work/log" >&2
    exit 1
}

# bench_stop: stops the dsond bench_start started, if it still runs.
bench_stop() {
    if [ -n "$server_pid" ] && kill -0 "$server_pid" 2>/dev/null; then
        kill "$server_pid" 2>/dev/null
        wait "$server_pid" 2>/dev/null
    fi
    server_pid=""
}

bench_cleanup() {
    bench_stop
    if [ -n "${BENCH_KEEP:-}" ]; then echo "$bench_name: kept $work" >&2; else rm -rf "$work"; fi
}
trap bench_cleanup EXIT
trap 'exit 130' INT TERM

command -v curl >/dev/null 2>&1 || die "curl is not installed (make deps installs it)"
if [ ! -x "$bin" ]; then
    make --no-print-directory "$bin" >/dev/null || die "cannot build $bin"
fi

# bench_start ARG...: `dsond serve --listen 127.0.0.1:0 ARG...` with its log
# in $work/log (the request lines, one per request, left out), waiting
# until it says where it listens and /healthz answers 200.
bench_start() {
    "$bin" serve --listen 127.0.0.1:0 "$@" \
        > >(grep --line-buffered -v '"msg":"request"' >"$work/log") 2>&1 &
    server_pid=$!
    local port=""
    for _ in $(seq 1 100); do
        port=$(grep -o '"msg":"listening".*"port":[0-9]*' "$work/log" 2>/dev/null | grep -o '"port":[0-9]*' | cut -d: -f2)
        [ -n "$port" ] && break
        kill -0 "$server_pid" 2>/dev/null || die "dsond exited at start"
        sleep 0.1
    done
    [ -n "$port" ] || die "dsond did not say where it listens"
    base="http://127.0.0.1:$port"
    for _ in $(seq 1 100); do
        [ "$(curl -s -o /dev/null -w '%{http_code}' "$base/healthz")" = 200 ] && return 0
        sleep 0.1
    done
    die "GET /healthz does not answer 200"
}

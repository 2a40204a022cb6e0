#!/usr/bin/env bash
# Runs every `curl` line of the README's sh code blocks, in order, against a
# real dsond on a free port with the demo figure ingested, so that the README
# cannot drift from the server. A line may end in "# -> NNN" to expect that
# status; otherwise any 2xx passes. Then checks that the README's shell
# blocks never change the reader's umask outside a subshell and that its
# links stay in the repository. Ends with "RESULT readme P F".
set -u
cd "$(dirname "$0")/.."
bin=${DSOND_BIN:-build/dsond}
work=$(mktemp -d)
passed=0
failed=0
cleanup() {
    [ -n "${server_pid:-}" ] && kill "$server_pid" 2>/dev/null && wait "$server_pid" 2>/dev/null
    rm -rf "$work"
}
trap cleanup EXIT

# What `make run` ingests before serving.
for demo in /data/dsond/Demo/DemoFigure.dsf:deploy/demo/DemoFigure.dsf \
            /data/dsond/Demo/Morphs/DemoMorphs.dsf:deploy/demo/DemoMorphs.dsf \
            /Scenes/dsond/DemoScene.duf:deploy/demo/DemoScene.duf \
            /Presets/dsond/DemoWave.duf:deploy/demo/DemoWave.duf; do
    "$bin" ingest --db "$work/db.sqlite" --as "${demo%%:*}" "${demo#*:}" >/dev/null || {
        echo "FAIL readme/ingest-demo ${demo#*:}"; echo "RESULT readme 0 1"; exit 1; }
done
"$bin" serve --listen 127.0.0.1:0 --db "$work/db.sqlite" --threads 2 >"$work/log" 2>&1 &
server_pid=$!
port=""
for _ in $(seq 1 100); do
    port=$(grep -o '"msg":"listening".*"port":[0-9]*' "$work/log" 2>/dev/null | grep -o '"port":[0-9]*' | cut -d: -f2)
    [ -n "$port" ] && break
    sleep 0.1
done
if [ -z "$port" ]; then
    cat "$work/log"; echo "FAIL readme/start-server"; echo "RESULT readme 0 1"; exit 1
fi

n=0
while IFS= read -r line; do
    n=$((n + 1))
    expect=""
    if [[ "$line" =~ \#\ -\>\ ([0-9]{3})[[:space:]]*$ ]]; then
        expect=${BASH_REMATCH[1]}
    fi
    command=${line%%  #*}
    command=${command//localhost:8080/localhost:$port}
    status=$(bash -c "$command -o '$work/body' -w '%{http_code}'" 2>"$work/stderr")
    ok=0
    if [ -n "$expect" ]; then
        [ "$status" = "$expect" ] && ok=1
    else
        [[ "$status" =~ ^2[0-9][0-9]$ ]] && ok=1
    fi
    if [ $ok -eq 1 ]; then
        passed=$((passed + 1))
        echo "ok   readme/curl-$n ($status) $line"
    else
        failed=$((failed + 1))
        echo "FAIL readme/curl-$n (got $status, expected ${expect:-2xx}) $line"
        head -c 600 "$work/body"; echo; cat "$work/stderr"
    fi
done < <(awk '/^```sh/{inblock=1; next} /^```/{inblock=0} inblock && /^curl /' README.md)

# What the README must not do to its reader (issue 11's README findings):
# change the caller's shell with a bare umask, or point at files that are
# not in the repository.
check() {
    if [ -z "$2" ]; then
        passed=$((passed + 1)); echo "ok   readme/$1"
    else
        failed=$((failed + 1)); echo "FAIL readme/$1"; echo "$2"
    fi
}
check umask-only-in-a-subshell "$(awk '/^```sh/{inblock=1; next} /^```/{inblock=0}
    inblock && /umask/ && !/^\(umask [0-7]+;[^()]*\)/' README.md)"
links=""
while IFS= read -r target; do
    target=${target%%#*}
    case "$target" in
        ''|http://*|https://*|mailto:*) continue ;;
        /*|../*|*/../*) links="$links$target (outside the repository)"$'\n' ;;
        *) [ -e "$target" ] || links="$links$target (no such file)"$'\n' ;;
    esac
done < <(grep -o '\]([^)]*)' README.md | sed 's/^](//; s/)$//')
check links-stay-in-the-repository "$links$(grep -n '\.\./shared' README.md)"

if grep -q -E 'AddressSanitizer|runtime error' "$work/log"; then
    echo "FAIL readme/server-sanitizer-report"; grep -E -A20 'AddressSanitizer|runtime error' "$work/log" | head -40
    failed=$((failed + 1))
fi
echo "RESULT readme $passed $failed"
[ $failed -eq 0 ]

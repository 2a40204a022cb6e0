#!/usr/bin/env bash
# Runs the client examples of deploy/examples/ (Python, standard library;
# JavaScript, fetch under node) against a real dsond on a free port holding
# what `make run` ingests, and checks what they report against dsond itself:
# the arm's positions equal an independent POST of the pose they used, each
# local matrix composes into its world matrix, the ETag revalidates with
# 304, the picture is SVG, and the two clients agree to the last bit.
# Prints one ok/FAIL line per check and ends with "RESULT examples P F".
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
ok() { passed=$((passed + 1)); echo "ok   examples/$1"; }
fail() { failed=$((failed + 1)); echo "FAIL examples/$1${2:+: $2}"; }

for demo in /data/dsond/Demo/DemoFigure.dsf:deploy/demo/DemoFigure.dsf \
            /data/dsond/Demo/Morphs/DemoMorphs.dsf:deploy/demo/DemoMorphs.dsf \
            /Scenes/dsond/DemoScene.duf:deploy/demo/DemoScene.duf \
            /Presets/dsond/DemoWave.duf:deploy/demo/DemoWave.duf; do
    "$bin" ingest --db "$work/db.sqlite" --as "${demo%%:*}" "${demo#*:}" >/dev/null ||
        { fail ingest-demo "${demo#*:}"; echo "RESULT examples $passed $failed"; exit 1; }
done
"$bin" serve --listen 127.0.0.1:0 --db "$work/db.sqlite" --threads 2 >"$work/log" 2>&1 &
server_pid=$!
port=""
for _ in $(seq 1 100); do
    port=$(grep -o '"msg":"listening".*"port":[0-9]*' "$work/log" 2>/dev/null | grep -o '"port":[0-9]*' | cut -d: -f2)
    [ -n "$port" ] && break
    sleep 0.1
done
[ -n "$port" ] || { cat "$work/log"; fail start-server; echo "RESULT examples $passed $failed"; exit 1; }
url="http://127.0.0.1:$port"

command -v node >/dev/null || fail node-installed "no node: make deps installs nodejs"

run() { # name, then the command; keeps its stdout in $work/name.out
    local name=$1
    shift
    if "$@" >"$work/$name.out" 2>"$work/$name.err"; then
        ok "$name"
    else
        fail "$name" "$(head -c 400 "$work/$name.err")"
    fi
}
run python-runs python3 deploy/examples/pose_figure.py --url "$url" --svg "$work/python.svg"
run python-json python3 deploy/examples/pose_figure.py --url "$url" --json
if command -v node >/dev/null; then
    run javascript-runs node deploy/examples/pose_figure.mjs --url "$url" --svg "$work/javascript.svg"
    run javascript-json node deploy/examples/pose_figure.mjs --url "$url" --json
fi

# What they report, against dsond's own answer to the pose they say they used.
python3 - "$url" "$work" >"$work/checks" 2>&1 <<'PY'
import json, sys, urllib.request
url, work = sys.argv[1], sys.argv[2]
def report(ok, name, detail=""):
    print(("ok   examples/" if ok else "FAIL examples/") + name + ("" if ok else ": " + detail))
def load(name):
    try:
        return json.load(open("%s/%s-json.out" % (work, name)))
    except (OSError, ValueError) as error:
        report(False, name + "-output", str(error))
        return None
results = {name: load(name) for name in ("python", "javascript")}
for name, r in results.items():
    if r is None:
        continue
    body = json.dumps({"figure": r["figure"], "channels": r["pose"]}).encode()
    req = urllib.request.Request(url + "/v1/transforms", data=body,
                                 headers={"Content-Type": "application/json"})
    answer = json.load(urllib.request.urlopen(req))
    truth = {n["id"]: n["position"] for n in answer["nodes"]}
    report(all(truth[bone] == p for bone, p in r["positions"].items()) and len(r["positions"]) == 4,
           name + "-positions-are-dsond's", json.dumps(r["positions"]))
    report(r["worst_local_error"] < 1e-9, name + "-local-matrices-compose", str(r["worst_local_error"]))
    report(r["etag_revalidation"] == 304, name + "-etag-revalidates", str(r["etag_revalidation"]))
    report(r["instances"] == ["/Scenes/dsond/DemoScene.duf#DemoFigure-1"] and r["unmatched"] == [],
           name + "-finds-the-scene-instance", json.dumps(r["instances"]))
    report(r["local_hand"][12:15] == [27.5, -1.0, 1.0], name + "-hand-offset-with-the-dial",
           json.dumps(r["local_hand"]))
    try:
        picture = open("%s/%s.svg" % (work, name)).read()
        report(picture.startswith('<svg xmlns="http://www.w3.org/2000/svg"') and picture.count("circle") >= 44,
               name + "-saves-the-picture")
    except OSError as error:
        report(False, name + "-saves-the-picture", str(error))
if all(results.values()):
    report(results["python"] == results["javascript"], "python-and-javascript-agree")
PY
cat "$work/checks"
passed=$((passed + $(grep -c '^ok ' "$work/checks")))
failed=$((failed + $(grep -c '^FAIL ' "$work/checks")))
grep -q -E '^(ok|FAIL) ' "$work/checks" || fail report-checks "the comparison did not run"

if grep -q -E 'AddressSanitizer|runtime error' "$work/log"; then
    fail server-sanitizer-report
    grep -E -A20 'AddressSanitizer|runtime error' "$work/log" | head -40
fi
echo "RESULT examples $passed $failed"
[ $failed -eq 0 ]

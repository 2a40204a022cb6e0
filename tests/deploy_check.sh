#!/usr/bin/env bash
# deploy_check: the deployment files are what they claim to be.
#
#   tests/deploy_check.sh            (from the repository root; make test runs it)
#
# Prints "ok  deploy/NAME", "FAIL deploy/NAME" (with the reason indented
# below) or "skip deploy/NAME (why)" per check and ends with
# "RESULT deploy PASSED FAILED SKIPPED"; exits non-zero when any check failed.
#
#   install          `make install DESTDIR=tmp PREFIX=/usr/local` (unprivileged
#                    paths only) installs the binary, the unit, the help text,
#                    the environment example, the OpenAPI document and the
#                    demo files its externalValue examples name (each installed)
#   unit-verify      `systemd-analyze verify` accepts the installed unit (its
#                    ExecStart pointed at the installed binary), with no warning
#   unit-hardening   the unit sets every sandboxing option deploy/ promises
#   unit-exposure    `systemd-analyze security --offline` rates it 2.0 or better
#   sandbox-layout   (root, no systemd) the mount namespace the next check runs
#                    in is what ProtectSystem=strict, ProtectHome=yes,
#                    PrivateTmp=yes, PrivateDevices=yes and StateDirectory= make
#   sandbox-serve    dsond starts, answers the probes, takes an upload, answers
#                    a transform query, scans a content root, deletes a file
#                    and exits 0 on SIGTERM under the unit's own restrictions,
#                    and the kernel says it runs filtered, with no_new_privs, no
#                    capabilities and (as root) the dynamic uid. With systemd as
#                    PID 1 this is sandbox-systemd-run: a transient service with
#                    the unit's settings. Otherwise a small seccomp supervisor
#                    (at the end of this file) applies the unit's
#                    SystemCallFilter= (expanded by systemd-analyze),
#                    SystemCallArchitectures=, RestrictAddressFamilies=,
#                    MemoryDenyWriteExecute=, LockPersonality=,
#                    RestrictNamespaces=, NoNewPrivileges=, the empty
#                    CapabilityBoundingSet= and a dynamic uid, and any call the
#                    filter denies fails the check, named
#   sandbox-bites    the same supervisor with one needed call (listen) taken
#                    out of the list stops dsond and names the call, so a
#                    clean run means something
#   k8s-manifests    deploy/k8s parses (python3-yaml) and has the probes,
#                    security contexts, resources, emptyDir caches, preStop,
#                    PDB and HPA; one writer (a single recreated pod whose
#                    init container builds the cache with ingest --root from
#                    the read-only content, with the token) and read
#                    replicas (whose init container runs dsond snapshot from
#                    the writer Service they follow, DSOND_FOLLOW), the
#                    Services splitting reads and writes between them
#   compose          deploy/compose.yaml parses and has the read-only content
#                    bind, the named cache volume, the token secret, the warm-up
#   openapi-yaml     schema/openapi.yaml is YAML whose data equals its JSON
#   dockerfile       two debian:12-slim stages, `make` and `make install
#                    PREFIX=/usr/local DESTDIR=`, runtime libraries only,
#                    numeric USER, exec-form ENTRYPOINT and HEALTHCHECK, no
#                    trailing comments
set -u
cd "$(dirname "$0")/.." || exit 1

passed=0
failed=0
skipped=0
# ok NAME [DETAIL]: DETAIL goes on a "#" line of its own.
ok() {
    echo "ok  deploy/$1"
    [ -n "${2:-}" ] && echo "     # $2"
    passed=$((passed + 1))
}
fail() {
    echo "FAIL deploy/$1"
    shift
    printf '%s\n' "$@" | sed 's/^/     /'
    failed=$((failed + 1))
}
skip() {
    echo "skip deploy/$1 ($2)"
    skipped=$((skipped + 1))
}
# check NAME COMMAND...: ok when COMMAND succeeds, else FAIL with its output.
check() {
    local name=$1 out
    shift
    if out=$("$@" 2>&1); then ok "$name"; else fail "$name" "$out"; fi
}

DSOND=${DSOND_BIN:-build/dsond}
PY=/usr/bin/python3
[ -x "$PY" ] || PY=python3
WORK=$(mktemp -d "${TMPDIR:-/tmp}/deploy_check.XXXXXX")
SANDBOX_WORK=""
# DEPLOY_CHECK_KEEP=1 keeps the work directories (and says where).
cleanup() {
    [ -n "${SERVER_PID:-}" ] && kill "$SERVER_PID" 2>/dev/null
    if [ -n "${DEPLOY_CHECK_KEEP:-}" ]; then
        echo "# kept $WORK ${SANDBOX_WORK}" >&2
        return
    fi
    [ -n "$SANDBOX_WORK" ] && rm -rf "$SANDBOX_WORK"
    rm -rf "$WORK"
}
trap cleanup EXIT

if [ ! -x "$DSOND" ]; then
    make --no-print-directory "$DSOND" >/dev/null || { echo "RESULT deploy 0 1"; exit 1; }
fi

# ---------------------------------------------------------------- install
DEST=$WORK/dest
install_check() {
    make --no-print-directory install DESTDIR="$DEST" PREFIX=/usr/local BUILD="$(dirname "$DSOND")" \
        >"$WORK/install.log" 2>&1 || { cat "$WORK/install.log"; return 1; }
    local f missing=0
    for f in usr/local/bin/dsond usr/local/lib/systemd/system/dsond.service \
        usr/local/share/doc/dsond/dsond.txt usr/local/share/doc/dsond/dsond.env.example \
        usr/local/share/doc/dsond/openapi.yaml usr/local/share/doc/dsond/demo/DemoFigure.dsf \
        usr/local/share/doc/dsond/demo/DemoMorphs.dsf usr/local/share/doc/dsond/demo/DemoScene.duf \
        usr/local/share/doc/dsond/demo/DemoWave.duf usr/local/share/doc/dsond/demo/DemoPackage.zip; do
        [ -s "$DEST/$f" ] || { echo "missing $f"; missing=1; }
    done
    [ -x "$DEST/usr/local/bin/dsond" ] || { echo "dsond is not executable"; missing=1; }
    grep -q -- '--listen' "$DEST/usr/local/share/doc/dsond/dsond.txt" ||
        { echo "dsond.txt is not the --help text"; missing=1; }
    # The installed document is the source with its examples' files where they are installed.
    sed 's|"externalValue": "\.\./deploy/demo/|"externalValue": "demo/|' schema/openapi.yaml |
        cmp -s "$DEST/usr/local/share/doc/dsond/openapi.yaml" - ||
        { echo "openapi.yaml differs from schema/openapi.yaml beyond its externalValue paths"; missing=1; }
    local external
    for external in $(grep -o '"externalValue": "[^"]*"' "$DEST/usr/local/share/doc/dsond/openapi.yaml" |
                      cut -d'"' -f4); do
        [ -s "$DEST/usr/local/share/doc/dsond/$external" ] ||
            { echo "externalValue $external is not installed"; missing=1; }
    done
    local extra
    extra=$(cd "$DEST" && find . -type f | grep -v -e /bin/dsond -e /dsond.service \
        -e /dsond.txt -e /dsond.env.example -e /openapi.yaml -e /doc/dsond/demo/Demo)
    [ -z "$extra" ] || { echo "unexpected files: $extra"; missing=1; }
    # A PREFIX other than /usr/local moves the unit's paths with it.
    make --no-print-directory install DESTDIR="$WORK/dest2" PREFIX=/opt/dsond \
        BUILD="$(dirname "$DSOND")" >/dev/null 2>&1 || { echo "PREFIX=/opt/dsond failed"; return 1; }
    grep -q '^ExecStart=/opt/dsond/bin/dsond serve$' "$WORK/dest2/opt/dsond/lib/systemd/system/dsond.service" ||
        { echo "PREFIX=/opt/dsond: ExecStart not rewritten"; missing=1; }
    return $missing
}
check install install_check

UNIT=$DEST/usr/local/lib/systemd/system/dsond.service
[ -f "$UNIT" ] || UNIT=deploy/systemd/dsond.service

# The unit's value(s) of a key, one a line, in file order.
unit_values() { sed -n "s/^$1=//p" "$UNIT"; }
unit_last() { unit_values "$1" | tail -n 1; }

# ---------------------------------------------------------------- unit
VERIFY_UNIT=$WORK/verify/dsond.service
mkdir -p "$WORK/verify"
sed "s|^ExecStart=/usr/local/bin/dsond|ExecStart=$DEST/usr/local/bin/dsond|" "$UNIT" >"$VERIFY_UNIT"
if command -v systemd-analyze >/dev/null 2>&1; then
    verify_check() {
        local out
        out=$(systemd-analyze verify "$VERIFY_UNIT" 2>&1)
        local rc=$?
        # verify exits 0 on unknown keys and bad values, but says so.
        [ $rc -eq 0 ] && [ -z "$out" ] && return 0
        echo "$out"
        return 1
    }
    check unit-verify verify_check
    exposure_check() {
        local out
        out=$(systemd-analyze security --offline=yes --threshold=20 --no-pager "$VERIFY_UNIT" 2>&1)
        local rc=$?
        echo "$out" | grep 'Overall exposure'
        return $rc
    }
    if out=$(exposure_check 2>&1); then ok unit-exposure "$out"; else fail unit-exposure "$out"; fi
else
    skip unit-verify "systemd-analyze is not installed: make deps installs the systemd package"
    skip unit-exposure "systemd-analyze is not installed"
fi

hardening_check() {
    local bad=0 want
    while read -r want; do
        [ -n "$want" ] || continue
        grep -qxF "$want" "$UNIT" || { echo "missing: $want"; bad=1; }
    done <<'EOF'
ExecStart=/usr/local/bin/dsond serve
DynamicUser=yes
StateDirectory=dsond
ProtectSystem=strict
ProtectHome=yes
PrivateTmp=yes
PrivateDevices=yes
NoNewPrivileges=yes
CapabilityBoundingSet=
RestrictNamespaces=yes
LockPersonality=yes
MemoryDenyWriteExecute=yes
SystemCallArchitectures=native
SystemCallFilter=@system-service
EOF
    grep -q '^RestrictAddressFamilies=' "$UNIT" || { echo "missing: RestrictAddressFamilies="; bad=1; }
    grep -q '^Environment=DSOND_LISTEN=' "$UNIT" || { echo "missing: Environment=DSOND_LISTEN="; bad=1; }
    grep -q '^Environment=DSOND_DB=%S/dsond/' "$UNIT" || { echo "the cache is not in the state directory"; bad=1; }
    return $bad
}
check unit-hardening hardening_check

# ---------------------------------------------------------------- sandbox
# Expands a SystemCallFilter= group (or name) to syscall names, recursively.
expand_filter() {
    local item=$1
    case $item in
    @*)
        systemd-analyze syscall-filter --no-pager "$item" 2>/dev/null | tail -n +2 |
            sed -e 's/^[[:space:]]*//' -e '/^#/d' -e '/^$/d' |
            while read -r entry; do expand_filter "$entry"; done
        ;;
    *) echo "$item" ;;
    esac
}

# The unit's allow list, with systemd's rules: the first non-empty line
# decides the start (an allow list starts from @default, a "~" deny list
# from every known call); then plain lines add and "~" lines remove, in
# order; an empty value resets.
allowed_syscalls() {
    local line set_file=$WORK/allow.set started=0 item invert
    : >"$set_file"
    while IFS= read -r line; do
        if [ -z "$line" ]; then : >"$set_file"; started=0; continue; fi
        invert=0
        case $line in "~"*) invert=1; line=${line#\~} ;; esac
        if [ $started -eq 0 ]; then
            started=1
            if [ $invert -eq 0 ]; then expand_filter @default >"$set_file"; else expand_filter @known >"$set_file"; fi
        fi
        for item in $line; do
            if [ $invert -eq 0 ]; then
                expand_filter "$item" >>"$set_file"
            else
                sort -u "$set_file" | comm -23 - <(expand_filter "$item" | sort -u) >"$set_file.new"
                mv "$set_file.new" "$set_file"
            fi
        done
    done < <(unit_values SystemCallFilter)
    sort -u "$set_file"
}

build_sandbox() {
    mkdir -p "$WORK/sandbox-src"
    # One table of every syscall systemd knows, with this architecture's
    # number where it has one.
    {
        echo 'static const struct { const char *name; int nr; } syscall_names[] = {'
        expand_filter @known | sort -u | while read -r name; do
            printf '#ifdef __NR_%s\n    {"%s", __NR_%s},\n#endif\n' "$name" "$name" "$name"
        done
        echo '};'
    } >"$WORK/sandbox-src/syscall_names.h"
    sed -n "/^: <<'__SANDBOX_C__'\$/,/^__SANDBOX_C__\$/p" "$0" | sed '1d;$d' >"$WORK/sandbox-src/sandbox.c"
    ${CC:-cc} -std=c11 -O1 -Wall -Werror -include sys/syscall.h -I"$WORK/sandbox-src" \
        -o "$1" "$WORK/sandbox-src/sandbox.c"
}

# The mount namespace of a unit with ProtectSystem=strict (every mount
# read-only but the state directory, $1), ProtectHome=yes (/home, /root and
# /run/user empty and inaccessible), PrivateTmp=yes (fresh /tmp and
# /var/tmp) and PrivateDevices=yes (/dev with null, zero, full, random,
# urandom, tty, shm); then runs the rest of the arguments. Run by
# `unshare --mount --propagation private -- bash -c`, so nothing leaves it.
LAYOUT_SCRIPT='
    set -e
    state=$1; shift
    mount -n --bind "$state" "$state"
    findmnt -rno TARGET | while read -r target; do
        target=$(printf "%b" "$target")
        [ "$target" = "$state" ] && continue
        case $target in /proc|/proc/*) continue ;; esac
        mount -n -o remount,bind,ro "$target" 2>/dev/null || true
    done
    mount -n -o remount,bind,rw "$state"
    mount -n -t tmpfs -o mode=1777,nosuid,nodev tmpfs /tmp
    if [ -d /var/tmp ]; then mount -n -t tmpfs -o mode=1777,nosuid,nodev tmpfs /var/tmp; fi
    for home in /home /root /run/user; do
        if [ -d "$home" ]; then mount -n -t tmpfs -o ro,mode=000 tmpfs "$home"; fi
    done
    mkdir /tmp/.dev
    mount -n -t tmpfs -o mode=755,nosuid,noexec tmpfs /tmp/.dev
    for node in null zero full random urandom tty; do
        touch /tmp/.dev/$node
        mount -n --bind /dev/$node /tmp/.dev/$node
    done
    mkdir /tmp/.dev/shm /tmp/.dev/pts
    mount -n -t tmpfs -o mode=1777,nosuid,nodev tmpfs /tmp/.dev/shm
    mount -n --move /tmp/.dev /dev
    rmdir /tmp/.dev
    exec "$@"'

# Runs $DSOND under the sandbox described by the unit and exercises it.
# $1: "full" (mount namespace and dynamic uid; needs root) or "seccomp".
# $2: file of allowed syscall names. Writes $SANDBOX_WORK/report and
# $SANDBOX_WORK/out.log; returns the first failed step's message on stdout.
sandbox_run() {
    local layout=$1 allow_file=$2 sbx=$SANDBOX_WORK/bin/sandbox
    local state_root=$SANDBOX_WORK/state content=$SANDBOX_WORK/content
    rm -rf "$state_root" && mkdir -p "$state_root/dsond"
    local uid=61234
    local -a sandbox_args=(--syscalls "$allow_file" --report-fd 3)
    local families
    families=$(unit_last RestrictAddressFamilies | tr ' ' ',')
    [ -n "$families" ] && sandbox_args+=(--families "$families")
    [ "$(unit_last MemoryDenyWriteExecute)" = yes ] && sandbox_args+=(--mdwe)
    [ "$(unit_last LockPersonality)" = yes ] && sandbox_args+=(--lock-personality)
    [ "$(unit_last RestrictNamespaces)" = yes ] && sandbox_args+=(--restrict-namespaces)
    [ "$(unit_last SystemCallArchitectures)" = native ] && sandbox_args+=(--native)
    [ "$(unit_last NoNewPrivileges)" = yes ] && sandbox_args+=(--no-new-privs)
    [ -n "$(grep -x 'CapabilityBoundingSet=' "$UNIT")" ] && sandbox_args+=(--drop-caps)
    if [ "$layout" = full ]; then
        chown -R "$uid:$uid" "$state_root/dsond"
        chmod 0750 "$state_root/dsond"
        sandbox_args+=(--uid "$uid" --gid "$uid")
    fi

    # The unit's environment, %S being the state directory root; the
    # listen port is 0 (any free one) and the content root a fixture copy.
    local -a env=(PATH=/usr/bin:/bin)
    local assignment
    while IFS= read -r assignment; do
        env+=("${assignment//%S/$state_root}")
    done < <(unit_values Environment)
    env+=(DSOND_LISTEN=127.0.0.1:0 "DSOND_CONTENT_ROOTS=$content" DSOND_DRAIN_SECONDS=5)
    # LeakSanitizer's exit check ptraces the process, which the filter
    # rightly denies; the other suites check leaks.
    grep -qa -e libasan -e __lsan "$SANDBOX_WORK/bin/dsond" && env+=(ASAN_OPTIONS=detect_leaks=0)

    local -a command=(env -i "${env[@]}" "$sbx" "${sandbox_args[@]}" -- "$SANDBOX_WORK/bin/dsond" serve)
    if [ "$layout" = full ]; then
        command=(unshare --mount --propagation private -- bash -c "$LAYOUT_SCRIPT" layout "$state_root/dsond" "${command[@]}")
    fi

    "${command[@]}" >"$SANDBOX_WORK/out.log" 2>"$SANDBOX_WORK/err.log" 3>"$SANDBOX_WORK/report" &
    SERVER_PID=$!
    local port="" i
    for i in $(seq 1 200); do
        port=$(sed -n 's/.*"msg":"listening".*"port":\([0-9]*\).*/\1/p' "$SANDBOX_WORK/out.log" | head -n 1)
        [ -n "$port" ] && break
        kill -0 "$SERVER_PID" 2>/dev/null || break
        sleep 0.05
    done
    local result=""
    if [ -z "$port" ]; then
        result="dsond did not start: $(tail -n 5 "$SANDBOX_WORK/err.log" "$SANDBOX_WORK/out.log")"
    else
        result=$(sandbox_exercise "http://127.0.0.1:$port")
        [ -n "$result" ] || result=$(sandbox_status "$layout" "$uid")
    fi
    if kill -0 "$SERVER_PID" 2>/dev/null; then
        kill -TERM "$SERVER_PID"
        local waited=0
        while kill -0 "$SERVER_PID" 2>/dev/null && [ $waited -lt 150 ]; do sleep 0.1; waited=$((waited + 1)); done
        kill -0 "$SERVER_PID" 2>/dev/null && { kill -KILL "$SERVER_PID"; result=${result:-"dsond did not stop within 15 s of SIGTERM"}; }
    fi
    wait "$SERVER_PID"
    local status=$?
    SERVER_PID=""
    [ -z "$result" ] && [ $status -ne 0 ] && result="dsond exited with status $status after SIGTERM"
    echo "$result"
}

# What the kernel says about the running dsond (the supervisor's child):
# under a filter, no new privileges, no capabilities, the dynamic uid.
sandbox_status() {
    local pid status
    pid=$(ps --ppid "$SERVER_PID" -o pid= 2>/dev/null | tr -d ' ' | head -n 1)
    [ -n "$pid" ] || { echo "no dsond process under the supervisor"; return; }
    status=$(cat "/proc/$pid/status" 2>/dev/null)
    grep -q "^Seccomp:[[:space:]]*2$" <<<"$status" || { echo "dsond runs without a seccomp filter"; return; }
    grep -q "^NoNewPrivs:[[:space:]]*1$" <<<"$status" || { echo "dsond runs without no_new_privs"; return; }
    grep -q "^CapBnd:[[:space:]]*0*$" <<<"$status" || { echo "dsond has a capability bounding set"; return; }
    grep -q "^CapEff:[[:space:]]*0*$" <<<"$status" || { echo "dsond has effective capabilities"; return; }
    if [ "$1" = full ]; then
        grep -q "^Uid:[[:space:]]*$2[[:space:]]" <<<"$status" || { echo "dsond does not run as uid $2"; return; }
        grep -q "^Groups:[[:space:]]*$" <<<"$status" || { echo "dsond has supplementary groups"; return; }
    fi
}

# The requests a deployment makes: probes, an upload, queries, a scan.
sandbox_exercise() {
    local base=$1 code
    code=$(curl -s -o /dev/null -w '%{http_code}' "$base/healthz") || true
    [ "$code" = 200 ] || { echo "GET /healthz: $code"; return; }
    code=$(curl -s -o /dev/null -w '%{http_code}' "$base/readyz") || true
    [ "$code" = 200 ] || { echo "GET /readyz: $code"; return; }
    code=$(curl -s -o /dev/null -w '%{http_code}' -T deploy/demo/DemoFigure.dsf \
        "$base/v1/files/data/dsond/Demo/DemoFigure.dsf") || true
    [ "$code" = 201 ] || { echo "PUT the demo figure: $code"; return; }
    code=$(curl -s -o /dev/null -w '%{http_code}' -G "$base/v1/transforms" \
        --data-urlencode 'figure=/data/dsond/Demo/DemoFigure.dsf#DemoFigure' \
        --data-urlencode 'l_upperarm?rotation/z=45') || true
    [ "$code" = 200 ] || { echo "GET /v1/transforms: $code"; return; }
    code=$(curl -s -o /dev/null -w '%{http_code}' -X POST "$base/v1/scan") || true
    [ "$code" = 202 ] || { echo "POST /v1/scan: $code"; return; }
    local state="" i
    for i in $(seq 1 100); do
        state=$(curl -s "$base/v1/scan" | sed -n 's/.*"state":"\([a-z]*\)".*/\1/p')
        [ "$state" = done ] || [ "$state" = failed ] && break
        sleep 0.1
    done
    [ "$state" = done ] || { echo "the scan ended \"$state\""; return; }
    local ingested
    ingested=$(curl -s "$base/v1/scan" | sed -n 's/.*"files_ingested":\([0-9]*\).*/\1/p')
    [ "${ingested:-0}" -gt 0 ] || { echo "the scan ingested no file"; return; }
    code=$(curl -s -o /dev/null -w '%{http_code}' -X DELETE "$base/v1/files/data/dsond/Demo/DemoFigure.dsf") || true
    [ "$code" = 200 ] || { echo "DELETE the demo figure: $code"; return; }
}

# A directory outside /tmp and /home, which the sandbox hides, for the
# binaries, the content root and the state directory.
case $PWD in
/home/* | /root/* | /tmp/* | /var/tmp/* | /run/user/*) SANDBOX_WORK=$(mktemp -d /var/lib/dsond-check.XXXXXX 2>/dev/null) ;;
*) mkdir -p build && SANDBOX_WORK=$(mktemp -d "$PWD/build/deploy-check.XXXXXX") ;;
esac
if [ -n "$SANDBOX_WORK" ]; then
    chmod 0755 "$SANDBOX_WORK"
    mkdir -p "$SANDBOX_WORK/bin" "$SANDBOX_WORK/content"
    cp "$DEST/usr/local/bin/dsond" "$SANDBOX_WORK/bin/" 2>/dev/null || cp "$DSOND" "$SANDBOX_WORK/bin/"
    cp -r tests/fixtures/library/. "$SANDBOX_WORK/content/"
    chmod -R a+rX "$SANDBOX_WORK/bin" "$SANDBOX_WORK/content"
fi

pid1=$(ps -p 1 -o comm= 2>/dev/null | tr -d ' ')
if [ -z "$SANDBOX_WORK" ]; then
    fail sandbox "cannot create a work directory outside /tmp and /home"
elif [ "$pid1" = systemd ] && command -v systemd-run >/dev/null 2>&1 && [ "$(id -u)" -eq 0 ]; then
    # The real thing: a transient service with the unit's [Service]
    # settings, on a free port, with the fixture library as content root.
    systemd_run_check() {
        local port=$((20000 + RANDOM % 10000)) line
        local -a props=()
        while IFS= read -r line; do
            line=${line//%S//var/lib}
            case $line in
            ExecStart=* | Type=* | Restart* | EnvironmentFile=* | '' | '#'* | '['*) ;;
            Environment=DSOND_LISTEN=*) props+=(-p "Environment=DSOND_LISTEN=127.0.0.1:$port") ;;
            *) props+=(-p "$line") ;;
            esac
        done < <(sed -n '/^\[Service\]/,/^\[/p' "$UNIT")
        props+=(-p "Environment=DSOND_CONTENT_ROOTS=$SANDBOX_WORK/content")
        local name=dsond-check-$$
        systemd-run --unit="$name" --quiet "${props[@]}" "$SANDBOX_WORK/bin/dsond" serve || return 1
        local i code=""
        for i in $(seq 1 100); do
            code=$(curl -s -o /dev/null -w '%{http_code}' "http://127.0.0.1:$port/readyz") && [ "$code" = 200 ] && break
            sleep 0.1
        done
        local result
        result=$(sandbox_exercise "http://127.0.0.1:$port")
        systemctl stop "$name"
        [ -z "$result" ] || { echo "$result"; journalctl -u "$name" --no-pager | tail -n 20; return 1; }
    }
    check sandbox-systemd-run systemd_run_check
elif ! command -v systemd-analyze >/dev/null 2>&1; then
    skip sandbox "systemd-analyze is needed to expand SystemCallFilter="
else
    # systemd is not PID 1 here (a container): apply the unit's
    # restrictions with the supervisor at the end of this file.
    layout=seccomp
    if [ "$(id -u)" -eq 0 ] && unshare --mount --propagation private true 2>/dev/null; then
        layout=full
    fi
    if ! build_sandbox "$WORK/sandbox" >"$WORK/build_sandbox.log" 2>&1; then
        fail sandbox-build "$(cat "$WORK/build_sandbox.log")"
    else
        install -m 0755 "$WORK/sandbox" "$SANDBOX_WORK/bin/sandbox"
        allowed_syscalls >"$SANDBOX_WORK/allowed"
        if [ "$layout" = full ]; then
            # The layout itself: the root is read-only, the state directory
            # writable, /tmp private, /home hidden, /dev minimal.
            layout_check() {
                rm -rf "$SANDBOX_WORK/state" && mkdir -p "$SANDBOX_WORK/state/dsond"
                chown 61234:61234 "$SANDBOX_WORK/state/dsond"
                local probe='
                    touch "$1/probe" || { echo "state directory not writable"; exit 1; }
                    for d in /usr /etc /var "$(dirname "$1")"; do
                        touch "$d/.deploy-check-probe" 2>/dev/null && { echo "$d is writable"; exit 1; }
                    done
                    [ -z "$(ls -A /tmp)" ] || { echo "/tmp is not private"; exit 1; }
                    for h in /home /root; do
                        [ -d "$h" ] && ls "$h" >/dev/null 2>&1 && { echo "$h is readable"; exit 1; }
                    done
                    [ -c /dev/null ] && [ -c /dev/urandom ] || { echo "/dev/null or /dev/urandom missing"; exit 1; }
                    [ ! -e /dev/sda ] && [ ! -e /dev/vda ] && [ ! -e /dev/kmsg ] || { echo "/dev is not private"; exit 1; }
                    exit 0'
                unshare --mount --propagation private -- bash -c "$LAYOUT_SCRIPT" layout "$SANDBOX_WORK/state/dsond" \
                    setpriv --reuid 61234 --regid 61234 --clear-groups -- sh -c "$probe" probe "$SANDBOX_WORK/state/dsond"
            }
            check sandbox-layout layout_check
        else
            skip sandbox-layout "not root or no mount namespaces: only the seccomp filter, no-new-privs and the capability bounding set are applied"
        fi

        result=$(sandbox_run "$layout" "$SANDBOX_WORK/allowed")
        denied=$(grep '^denied ' "$SANDBOX_WORK/report" 2>/dev/null | sort | uniq -c)
        mode=$(sed -n 's/^# sandbox: //p' "$SANDBOX_WORK/report" | head -n 1)
        if [ -z "$result" ] && [ -z "$denied" ]; then
            ok sandbox-serve "$layout layout; $mode; $(wc -l <"$SANDBOX_WORK/allowed") syscall names allowed"
        else
            fail sandbox-serve "${result:-the calls below were denied}" "$denied" \
                "$(tail -n 5 "$SANDBOX_WORK/err.log")"
        fi
        # The same supervisor, with listen(2) taken out: dsond must fail and
        # the report must name the call.
        grep -vx listen "$SANDBOX_WORK/allowed" >"$SANDBOX_WORK/allowed-no-listen"
        result=$(sandbox_run "$layout" "$SANDBOX_WORK/allowed-no-listen")
        if [ -n "$result" ] && grep -q 'denied SystemCallFilter listen' "$SANDBOX_WORK/report"; then
            ok sandbox-bites
        else
            fail sandbox-bites "without listen in the list: result \"$result\"; report:" \
                "$(cat "$SANDBOX_WORK/report")"
        fi
    fi
fi

# ---------------------------------------------------------------- manifests
manifest_check() {
    "$PY" - "$@" <<'PYEOF'
import sys, yaml

errors = []
def need(cond, what):
    if not cond:
        errors.append(what)

def load(path):
    with open(path) as f:
        return [d for d in yaml.safe_load_all(f) if d is not None]

def get(obj, *keys):
    for k in keys:
        if isinstance(obj, dict):
            obj = obj.get(k)
        elif isinstance(obj, list) and isinstance(k, int) and k < len(obj):
            obj = obj[k]
        else:
            return None
    return obj

def hardened(c, where):
    sc = c.get("securityContext") or {}
    need(sc.get("runAsNonRoot") is True, where + ": runAsNonRoot")
    need(isinstance(sc.get("runAsUser"), int) and sc["runAsUser"] > 0, where + ": numeric runAsUser")
    need(sc.get("readOnlyRootFilesystem") is True, where + ": readOnlyRootFilesystem")
    need(sc.get("allowPrivilegeEscalation") is False, where + ": allowPrivilegeEscalation false")
    need(get(sc, "capabilities", "drop") == ["ALL"], where + ": capabilities drop ALL")
    need(get(sc, "seccompProfile", "type") == "RuntimeDefault", where + ": seccompProfile RuntimeDefault")
    res = c.get("resources") or {}
    for kind in ("requests", "limits"):
        for r in ("cpu", "memory"):
            need(get(res, kind, r) is not None, where + ": resources." + kind + "." + r)

def mounts(c):
    return {m["mountPath"]: m for m in c.get("volumeMounts") or []}

what = sys.argv[1]
if what == "k8s":
    import glob, os
    docs = []
    for path in sorted(glob.glob("deploy/k8s/*.yaml")):
        docs.extend(load(path))
    def named(kind, name=None):
        found = [d for d in docs if d.get("kind") == kind and
                 (name is None or get(d, "metadata", "name") == name)]
        return found[0] if found else {}
    for kind in ("Deployment", "Service", "ConfigMap", "PodDisruptionBudget",
                 "HorizontalPodAutoscaler", "Kustomization"):
        need(any(d.get("kind") == kind for d in docs), "no " + kind)
    cmap = named("ConfigMap")
    cm = get(cmap, "data") or {}
    need(cm.get("DSOND_DB", "").startswith("/var/lib/dsond/"), "DSOND_DB in the cache volume")
    need(cm.get("DSOND_LISTEN", "").startswith("0.0.0.0:"), "DSOND_LISTEN on all addresses")
    # One writer (builds the cache, takes the writes) and the read replicas
    # (start from its snapshot, follow its change feed).
    writer, replicas = named("Deployment", "dsond-writer"), named("Deployment", "dsond")
    need(writer, "a Deployment dsond-writer (the writer)")
    need(replicas, "a Deployment dsond (the read replicas)")

    def pod_checks(dep, what):
        spec = get(dep, "spec", "template", "spec") or {}
        labels = get(dep, "spec", "template", "metadata", "labels") or {}
        selector = get(dep, "spec", "selector", "matchLabels") or {}
        need(selector and all(labels.get(k) == v for k, v in selector.items()),
             what + ": the selector matches the pod labels")
        need(isinstance(spec.get("terminationGracePeriodSeconds"), int), what + ": terminationGracePeriodSeconds")
        need(get(spec, "securityContext", "runAsNonRoot") is True, what + ": pod runAsNonRoot")
        need(get(spec, "securityContext", "seccompProfile", "type") == "RuntimeDefault", what + ": pod seccompProfile")
        volumes = {v["name"]: v for v in spec.get("volumes") or []}
        main = next((c for c in spec.get("containers") or [] if c.get("name") == "dsond"), None)
        need(main is not None, what + ": a container named dsond")
        main = main or {}
        hardened(main, what + " dsond")
        for probe, path in (("readinessProbe", "/readyz"), ("livenessProbe", "/healthz"),
                            ("startupProbe", "/healthz")):
            need(get(main, probe, "httpGet", "path") == path, "%s: %s on %s" % (what, probe, path))
        pre = get(main, "lifecycle", "preStop")
        need(pre is not None and ("sleep" in pre or "sleep" in " ".join(get(pre, "exec", "command") or [])),
             what + ": a preStop sleep")
        need(any(get(e, "configMapRef", "name") == get(cmap, "metadata", "name")
                 for e in main.get("envFrom") or []), what + ": env from the ConfigMap")
        m = mounts(main)
        cache = m.get("/var/lib/dsond")
        need(cache is not None and "emptyDir" in volumes.get(cache["name"], {}), what + ": the cache on an emptyDir")
        need("/tmp" in m, what + ": a writable /tmp (the root file system is read-only)")
        port = next((p for p in main.get("ports") or [] if p.get("name") == "http"), {})
        need(str(port.get("containerPort")) == cm.get("DSOND_LISTEN", ":").split(":")[-1],
             what + ": containerPort matches DSOND_LISTEN")
        env = {e.get("name"): e.get("value") for e in main.get("env") or []}
        inits = spec.get("initContainers") or []
        for c in inits:
            hardened(c, what + " " + c.get("name", "init"))
            need(mounts(c).get("/var/lib/dsond", {}).get("name") == (cache or {}).get("name"),
                 what + ": the init container shares the cache volume")
        return spec, volumes, main, m, env, inits, port, labels

    w_spec, w_volumes, w_main, w_mounts, w_env, w_inits, w_port, w_labels = pod_checks(writer, "writer")
    r_spec, r_volumes, r_main, r_mounts, r_env, r_inits, r_port, r_labels = pod_checks(replicas, "replicas")
    need(get(writer, "spec", "replicas") == 1, "writer: exactly one replica")
    need(get(writer, "spec", "strategy", "type") == "Recreate", "writer: recreated, never two at once")
    need("replicas" not in (replicas.get("spec") or {}), "replicas: no replicas count (the HPA owns it)")
    # The writer builds its cache offline from the content, then serves writes.
    build = [c for c in w_inits if "ingest" in " ".join((c.get("command") or []) + (c.get("args") or []))]
    need(len(build) == 1, "writer: an init container running dsond ingest")
    for c in build:
        text = " ".join((c.get("command") or []) + (c.get("args") or []))
        need("--root /content" in text and "/var/lib/dsond/" in text, "writer: ingest --root /content into the cache")
        need(mounts(c).get("/content", {}).get("readOnly") is True, "writer: init mounts content read-only")
    content = w_mounts.get("/content")
    need(content is not None and content.get("readOnly") is True, "writer: content mounted read-only")
    if content:
        need(get(w_volumes.get(content["name"], {}), "persistentVolumeClaim", "readOnly") is not False,
             "writer: content volume read-only")
    need(w_env.get("DSOND_CONTENT_ROOTS") == "/content", "writer: DSOND_CONTENT_ROOTS=/content")
    need("DSOND_FOLLOW" not in w_env and "--follow" not in " ".join(w_main.get("args") or []) and
         "--read-only" not in " ".join(w_main.get("args") or []), "writer: neither --follow nor --read-only")
    token = w_env.get("DSOND_TOKEN_FILE") or cm.get("DSOND_TOKEN_FILE")
    need(token is not None or cm.get("DSOND_ALLOW_ANONYMOUS_WRITES") == "true",
         "writer: a token file (non-loopback listening needs one)")
    if token:
        token_dir = token.rsplit("/", 1)[0]
        need(token_dir in w_mounts and "secret" in w_volumes.get(w_mounts[token_dir]["name"], {}),
             "writer: the token file comes from a secret mounted at " + token_dir)
    # The replicas start from the writer's snapshot and follow it.
    w_service = named("Service", "dsond-writer")
    need(w_service, "a Service dsond-writer")
    w_service_port = next((p.get("port") for p in get(w_service, "spec", "ports") or []), None)
    follow = r_env.get("DSOND_FOLLOW")
    need(follow is not None, "replicas: DSOND_FOLLOW names the writer")
    if follow:
        import re
        match = re.match(r"^http://([^:/]+)(?::(\d+))?/?$", follow)
        need(match is not None and match.group(1) == get(w_service, "metadata", "name") and
             int(match.group(2) or 80) == w_service_port,
             "replicas: DSOND_FOLLOW (%s) is the writer Service's name and port" % follow)
    fetch = [c for c in r_inits if "snapshot" in " ".join((c.get("command") or []) + (c.get("args") or []))]
    need(len(fetch) == 1, "replicas: an init container running dsond snapshot")
    for c in fetch:
        text = " ".join((c.get("command") or []) + (c.get("args") or []))
        c_env = {e.get("name"): e.get("value") for e in c.get("env") or []}
        need("/var/lib/dsond/" in text or cm.get("DSOND_DB", "").startswith("/var/lib/dsond/"),
             "replicas: the snapshot goes into the cache volume")
        need(c_env.get("DSOND_FOLLOW") == follow or ("--from " + str(follow)) in text,
             "replicas: the snapshot comes from the writer they follow")
    need("/content" not in r_mounts, "replicas: no content volume (read-only: nothing is loaded)")
    # Services: reads to the replicas, writes to the writer.
    svc = named("Service", "dsond")
    need(get(svc, "spec", "selector") == get(replicas, "spec", "selector", "matchLabels"),
         "the Service dsond selects the replicas")
    need(get(w_service, "spec", "selector") == get(writer, "spec", "selector", "matchLabels"),
         "the Service dsond-writer selects the writer")
    for service, labels, port in ((svc, r_labels, r_port), (w_service, w_labels, w_port)):
        need(any(p.get("targetPort") in ("http", port.get("containerPort")) for p in get(service, "spec", "ports") or []),
             get(service, "metadata", "name", ) + ": targets the http port")
    need(not all(w_labels.get(k) == v for k, v in (get(svc, "spec", "selector") or {}).items()),
         "the Service dsond does not send reads to the writer")
    pdb = named("PodDisruptionBudget")
    need(pdb.get("apiVersion") == "policy/v1", "PDB policy/v1")
    need(get(pdb, "spec", "selector", "matchLabels") == get(replicas, "spec", "selector", "matchLabels"),
         "the PDB selects the replicas")
    need(get(pdb, "spec", "minAvailable") is not None or get(pdb, "spec", "maxUnavailable") is not None, "PDB bound")
    hpa = named("HorizontalPodAutoscaler")
    need(hpa.get("apiVersion") == "autoscaling/v2", "HPA autoscaling/v2")
    need(get(hpa, "spec", "scaleTargetRef", "name") == get(replicas, "metadata", "name"), "the HPA scales the replicas")
    need(any(get(x, "resource", "name") == "cpu" for x in get(hpa, "spec", "metrics") or []), "the HPA scales on CPU")
    need((get(hpa, "spec", "minReplicas") or 1) >= 2, "at least 2 replicas (the PDB keeps 1)")
    kust = named("Kustomization")
    need(sorted(kust.get("resources") or []) ==
         sorted(os.path.basename(p) for p in glob.glob("deploy/k8s/*.yaml") if not p.endswith("kustomization.yaml")),
         "kustomization lists every manifest")
elif what == "compose":
    (doc,) = load("deploy/compose.yaml")
    services = doc.get("services") or {}
    svc = services.get("dsond") or {}
    need(svc, "a dsond service")
    need(get(svc, "read_only") is True, "read_only root file system")
    need(get(svc, "cap_drop") == ["ALL"], "cap_drop ALL")
    vols = svc.get("volumes") or []
    content = [v for v in vols if isinstance(v, dict) and v.get("target") == "/content"]
    need(content and content[0].get("type") == "bind" and content[0].get("read_only") is True,
         "the content root is a read-only bind mount")
    cache = [v for v in vols if isinstance(v, dict) and v.get("target") == "/var/lib/dsond"]
    need(cache and cache[0].get("type") == "volume" and cache[0].get("source") in (doc.get("volumes") or {}),
         "the cache is a named volume")
    need(get(doc, "secrets", "dsond_token") is not None and "dsond_token" in (svc.get("secrets") or []),
         "the token comes from a secret")
    build = get(services, "warm", "build") or svc.get("build") or {}
    need(build.get("dockerfile") == "deploy/Dockerfile" and build.get("context") == "..", "builds deploy/Dockerfile")
    need(get(svc, "depends_on", "warm", "condition") == "service_completed_successfully", "warms before serving")
    need("ingest" in " ".join(get(services, "warm", "entrypoint") or []), "warm runs dsond ingest")
if errors:
    print("\n".join(errors))
    sys.exit(1)
PYEOF
}
if "$PY" -c 'import yaml' 2>/dev/null; then
    check k8s-manifests manifest_check k8s
    check compose manifest_check compose
    openapi_yaml_check() {
        "$PY" -c '
import json, sys, yaml
text = open("schema/openapi.yaml").read()
as_yaml, as_json = yaml.safe_load(text), json.loads(text)
if as_yaml != as_json: sys.exit("YAML and JSON readings differ")
if not str(as_json.get("openapi", "")).startswith("3.1"): sys.exit("not OpenAPI 3.1")
'
    }
    check openapi-yaml openapi_yaml_check
else
    fail k8s-manifests "python3-yaml is missing (make deps installs it)"
fi

# ---------------------------------------------------------------- Dockerfile
dockerfile_check() {
    local f=deploy/Dockerfile bad=0
    # Instructions with their continuation lines joined.
    local joined
    joined=$(sed -e ':a' -e '/\\$/N; s/\\\n//; ta' "$f" | grep -v '^[[:space:]]*#' | grep -v '^[[:space:]]*$')
    [ "$(grep -c '^FROM debian:12-slim' <<<"$joined")" -ge 2 ] || { echo "not two debian:12-slim stages"; bad=1; }
    grep -q '^FROM debian:12-slim AS build' <<<"$joined" || { echo "no build stage"; bad=1; }
    grep -E '^RUN .*\bmake( |$)' <<<"$joined" | grep -q . || { echo "the build stage does not run make"; bad=1; }
    grep -E '^RUN .*make install .*PREFIX=/usr/local' <<<"$joined" | grep -q 'DESTDIR=' ||
        { echo "no make install PREFIX=/usr/local DESTDIR="; bad=1; }
    for dev in libmicrohttpd-dev libjansson-dev libsqlite3-dev zlib1g-dev; do
        grep -q "$dev" <<<"$joined" || { echo "build stage lacks $dev"; bad=1; }
    done
    local runtime
    runtime=$(awk '/^FROM /{n++} n==2' <<<"$joined")
    for lib in libmicrohttpd12 libjansson4 libsqlite3-0 zlib1g; do
        grep -qw "$lib" <<<"$runtime" || { echo "runtime stage lacks $lib"; bad=1; }
    done
    grep -q -- '-dev' <<<"$runtime" && { echo "runtime stage installs -dev packages"; bad=1; }
    grep -q 'COPY --from=build /out/usr/local/bin/dsond' <<<"$runtime" || { echo "the binary is not the installed one"; bad=1; }
    grep -Eq '^USER [0-9]+(:[0-9]+)?$' <<<"$runtime" || { echo "USER is not numeric"; bad=1; }
    grep -Eq '^ENTRYPOINT \["/usr/local/bin/dsond"\]$' <<<"$runtime" || { echo "ENTRYPOINT is not exec form"; bad=1; }
    grep -Eq '^HEALTHCHECK .*CMD \["/usr/local/bin/dsond", "healthcheck"\]$' <<<"$runtime" ||
        { echo "HEALTHCHECK is not exec-form dsond healthcheck"; bad=1; }
    grep -q '^VOLUME \["/var/lib/dsond"\]' <<<"$runtime" || { echo "no cache volume"; bad=1; }
    grep -q 'DSOND_LISTEN=0.0.0.0:8080' <<<"$runtime" || { echo "DSOND_LISTEN is not 0.0.0.0:8080"; bad=1; }
    grep -q 'DSOND_TOKEN_FILE=' <<<"$runtime" || { echo "no DSOND_TOKEN_FILE"; bad=1; }
    grep -q 'DSOND_CONTENT_ROOTS=/content' <<<"$runtime" || { echo "content root is not /content"; bad=1; }
    # Docker takes "# ..." after an instruction as arguments, not a comment.
    grep -nE '^[A-Z]+ .*[[:space:]]#' "$f" && { echo "trailing comments after instructions"; bad=1; }
    # The packages the build stage installs are the Makefile's build packages.
    local pkg
    for pkg in build-essential pkg-config libmicrohttpd-dev libjansson-dev libsqlite3-dev zlib1g-dev; do
        grep -q "$pkg" Makefile || { echo "Makefile DEB_PACKAGES lacks $pkg"; bad=1; }
    done
    [ -f deploy/Dockerfile.dockerignore ] && grep -qx build deploy/Dockerfile.dockerignore ||
        { echo "build/ is not ignored by the build context"; bad=1; }
    return $bad
}
check dockerfile dockerfile_check

echo "RESULT deploy $passed $failed $skipped"
[ "$failed" -eq 0 ]
exit $?

# The seccomp supervisor, compiled by build_sandbox from the lines between
# the markers (a here-document, so that bash never reads it as commands).
: <<'__SANDBOX_C__'
/*
 * sandbox: runs a program under the kernel-side restrictions of a systemd
 * unit, for checking a unit where systemd is not PID 1. What it applies,
 * in systemd's order: the capability bounding set emptied
 * (CapabilityBoundingSet=), a dynamic-user-like uid/gid with no
 * supplementary groups (DynamicUser=), PR_SET_NO_NEW_PRIVS
 * (NoNewPrivileges=), and one seccomp filter holding the allow list
 * (SystemCallFilter=, as expanded by systemd-analyze), the native
 * architecture only (SystemCallArchitectures=native), and the argument
 * checks of RestrictAddressFamilies=, MemoryDenyWriteExecute=,
 * LockPersonality= and RestrictNamespaces=.
 *
 * Where systemd would kill the process (a call outside the allow list) or
 * fail a call (EAFNOSUPPORT, EPERM), the filter hands the call to this
 * supervisor instead (SECCOMP_RET_USER_NOTIF), which writes one line per
 * denied call to the report file and fails the call the way systemd's
 * filter would fail it (EPERM for calls outside the list), so that one
 * run lists every violation. Without user notification support, denied
 * calls kill the process, as under systemd.
 *
 * usage: sandbox [--uid N] [--gid N] [--drop-caps] [--no-new-privs]
 *                [--syscalls FILE] [--families AF_X,AF_Y] [--mdwe]
 *                [--lock-personality] [--restrict-namespaces] [--native]
 *                [--report-fd N] -- PROGRAM [ARG]...
 * The report goes to descriptor N (default 2), which the program does not
 * inherit.
 * Exit status: the program's, 128 + signal when it was killed.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <grp.h>
#include <linux/audit.h>
#include <linux/filter.h>
#include <linux/seccomp.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/shm.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include "syscall_names.h" /* generated: static const struct {const char *name; int nr;} syscall_names[] */

#define NS_FLAGS                                                                                \
    (CLONE_NEWNS | CLONE_NEWCGROUP | CLONE_NEWUTS | CLONE_NEWIPC | CLONE_NEWUSER | CLONE_NEWPID | \
     CLONE_NEWNET)
#ifndef CLONE_NEWTIME
#define CLONE_NEWTIME 0x00000080
#endif
#ifndef SHM_EXEC
#define SHM_EXEC 0100000
#endif
#define ARG_LOW(i) (offsetof(struct seccomp_data, args) + 8 * (i))
#define MAX_NR 1024

static bool allowed[MAX_NR];
static bool have_allow_list;
static int families[32], family_count = -1; /* -1: no restriction */
static bool mdwe, lock_personality, restrict_ns, native_only;
static FILE *report;
static pid_t child;

static const char *name_of(int nr)
{
    for (size_t i = 0; i < sizeof syscall_names / sizeof syscall_names[0]; i++)
        if (syscall_names[i].nr == nr)
            return syscall_names[i].name;
    return "?";
}

static int nr_of(const char *name)
{
    for (size_t i = 0; i < sizeof syscall_names / sizeof syscall_names[0]; i++)
        if (strcmp(syscall_names[i].name, name) == 0)
            return syscall_names[i].nr;
    return -1;
}

static bool is_allowed(int nr)
{
    return !have_allow_list || (nr >= 0 && nr < MAX_NR && allowed[nr]);
}

static int family_of(const char *name)
{
    static const struct { const char *name; int value; } known[] = {
        {"AF_UNIX", AF_UNIX},     {"AF_LOCAL", AF_UNIX},   {"AF_INET", AF_INET},
        {"AF_INET6", AF_INET6},   {"AF_NETLINK", AF_NETLINK}, {"AF_PACKET", AF_PACKET},
    };
    for (size_t i = 0; i < sizeof known / sizeof known[0]; i++)
        if (strcmp(known[i].name, name) == 0)
            return known[i].value;
    return -1;
}

/* The filter, built instruction by instruction. */
static struct sock_filter prog[4096];
static size_t len;
static uint32_t deny_action;

static void emit(struct sock_filter instruction)
{
    if (len >= sizeof prog / sizeof prog[0]) {
        fprintf(stderr, "sandbox: filter too long\n");
        exit(125);
    }
    prog[len++] = instruction;
}

#define LD(offset) emit((struct sock_filter)BPF_STMT(BPF_LD | BPF_W | BPF_ABS, (offset)))
#define RET(value) emit((struct sock_filter)BPF_STMT(BPF_RET | BPF_K, (value)))
#define JEQ(k, jt, jf) emit((struct sock_filter)BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, (k), (jt), (jf)))
#define JSET(k, jt, jf) emit((struct sock_filter)BPF_JUMP(BPF_JMP | BPF_JSET | BPF_K, (k), (jt), (jf)))
#define JGE(k, jt, jf) emit((struct sock_filter)BPF_JUMP(BPF_JMP | BPF_JGE | BPF_K, (k), (jt), (jf)))
#define AND(k) emit((struct sock_filter)BPF_STMT(BPF_ALU | BPF_AND | BPF_K, (k)))

static uint32_t verdict(int nr)
{
    return is_allowed(nr) ? SECCOMP_RET_ALLOW : deny_action;
}

/* A block that runs only for syscall `nr`: `body` emits it and must end in RET. */
static void for_syscall(int nr, void (*body)(int))
{
    if (nr < 0)
        return;
    size_t at = len;
    JEQ((uint32_t)nr, 0, 0); /* jf patched below */
    body(nr);
    prog[at].jf = (unsigned char)(len - at - 1);
    LD(offsetof(struct seccomp_data, nr));
}

static void socket_body(int nr)
{
    LD(ARG_LOW(0));
    for (int i = 0; i < family_count; i++) {
        JEQ((uint32_t)families[i], 0, 1);
        RET(verdict(nr));
    }
    RET(deny_action);
}

static void mmap_body(int nr)
{
    LD(ARG_LOW(2));
    AND(PROT_EXEC | PROT_WRITE);
    JEQ(PROT_EXEC | PROT_WRITE, 0, 1);
    RET(deny_action);
    RET(verdict(nr));
}

static void mprotect_body(int nr)
{
    LD(ARG_LOW(2));
    JSET(PROT_EXEC, 0, 1);
    RET(deny_action);
    RET(verdict(nr));
}

static void shmat_body(int nr)
{
    LD(ARG_LOW(2));
    JSET(SHM_EXEC, 0, 1);
    RET(deny_action);
    RET(verdict(nr));
}

static void personality_body(int nr)
{
    LD(ARG_LOW(0));
    JEQ(0xffffffffu, 2, 0);
    JEQ(0 /* PER_LINUX */, 1, 0);
    RET(deny_action);
    RET(verdict(nr));
}

static void clone_body(int nr)
{
    LD(ARG_LOW(0));
    JSET(NS_FLAGS, 0, 1);
    RET(deny_action);
    RET(verdict(nr));
}

static void unshare_body(int nr)
{
    LD(ARG_LOW(0));
    JSET(NS_FLAGS | CLONE_NEWTIME, 0, 1);
    RET(deny_action);
    RET(verdict(nr));
}

static void deny_body(int nr)
{
    (void)nr;
    RET(deny_action);
}

/* clone3 passes its flags in memory: systemd answers ENOSYS so libc falls back to clone. */
static void clone3_body(int nr)
{
    (void)nr;
    RET(SECCOMP_RET_ERRNO | ENOSYS);
}

static void build(void)
{
    len = 0;
    if (native_only) {
        LD(offsetof(struct seccomp_data, arch));
        JEQ(AUDIT_ARCH_X86_64, 1, 0);
        RET(SECCOMP_RET_KILL_PROCESS);
    }
    LD(offsetof(struct seccomp_data, nr));
    if (native_only) {
        JGE(0x40000000u /* __X32_SYSCALL_BIT */, 0, 1);
        RET(SECCOMP_RET_KILL_PROCESS);
    }
    if (family_count >= 0)
        for_syscall(nr_of("socket"), socket_body);
    if (mdwe) {
        for_syscall(nr_of("mmap"), mmap_body);
        for_syscall(nr_of("mprotect"), mprotect_body);
        for_syscall(nr_of("pkey_mprotect"), mprotect_body);
        for_syscall(nr_of("shmat"), shmat_body);
    }
    if (lock_personality)
        for_syscall(nr_of("personality"), personality_body);
    if (restrict_ns) {
        for_syscall(nr_of("clone"), clone_body);
        for_syscall(nr_of("unshare"), unshare_body);
        for_syscall(nr_of("setns"), deny_body);
        for_syscall(nr_of("clone3"), clone3_body);
    }
    if (have_allow_list) {
        for (int nr = 0; nr < MAX_NR; nr++) {
            if (!allowed[nr])
                continue;
            JEQ((uint32_t)nr, 0, 1);
            RET(SECCOMP_RET_ALLOW);
        }
        RET(deny_action);
    } else {
        RET(SECCOMP_RET_ALLOW);
    }
}

/* Why the call in `n` was handed over, and the errno systemd's filter gives. */
static int classify(const struct seccomp_notif *n, char *why, size_t size)
{
    int nr = n->data.nr;
    const char *name = name_of(nr);
    unsigned low0 = (unsigned)(n->data.args[0] & 0xffffffffu);
    unsigned low2 = (unsigned)(n->data.args[2] & 0xffffffffu);
    if (!is_allowed(nr)) {
        snprintf(why, size, "SystemCallFilter %s(%d)", name, nr);
        return EPERM;
    }
    if (family_count >= 0 && strcmp(name, "socket") == 0) {
        snprintf(why, size, "RestrictAddressFamilies socket(family %u)", low0);
        return EAFNOSUPPORT;
    }
    if (mdwe && (strcmp(name, "mmap") == 0 || strcmp(name, "mprotect") == 0 ||
                 strcmp(name, "pkey_mprotect") == 0 || strcmp(name, "shmat") == 0)) {
        snprintf(why, size, "MemoryDenyWriteExecute %s(prot 0x%x)", name, low2);
        return EPERM;
    }
    if (lock_personality && strcmp(name, "personality") == 0) {
        snprintf(why, size, "LockPersonality personality(0x%x)", low0);
        return EPERM;
    }
    snprintf(why, size, "RestrictNamespaces %s(flags 0x%x)", name, low0);
    return EPERM;
}

static void forward(int signal_number)
{
    if (child > 0)
        kill(child, signal_number);
}

static void read_syscalls(const char *path)
{
    FILE *file = fopen(path, "r");
    char line[128];
    if (file == NULL) {
        perror(path);
        exit(125);
    }
    have_allow_list = true;
    while (fgets(line, sizeof line, file) != NULL) {
        line[strcspn(line, " \t\r\n")] = '\0';
        int nr = line[0] != '\0' ? nr_of(line) : -1;
        if (nr >= 0 && nr < MAX_NR)
            allowed[nr] = true; /* names of other architectures have no number here */
    }
    fclose(file);
}

static void read_families(const char *list)
{
    char *copy = strdup(list), *save = NULL;
    family_count = 0;
    for (char *part = strtok_r(copy, ", ", &save); part != NULL;
         part = strtok_r(NULL, ", ", &save)) {
        int value = family_of(part);
        if (value < 0) {
            fprintf(stderr, "sandbox: unknown address family %s\n", part);
            exit(125);
        }
        if (family_count < (int)(sizeof families / sizeof families[0]))
            families[family_count++] = value;
    }
    free(copy);
}

static void fail(const char *what)
{
    fprintf(stderr, "sandbox: %s: %s\n", what, strerror(errno));
    _exit(125);
}

int main(int argc, char **argv)
{
    long uid = -1, gid = -1;
    bool drop_caps = false, no_new_privs = false;
    int report_fd = 2;
    int first = argc;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--") == 0) {
            first = i + 1;
            break;
        } else if (strcmp(a, "--uid") == 0 && i + 1 < argc) {
            uid = atol(argv[++i]);
        } else if (strcmp(a, "--gid") == 0 && i + 1 < argc) {
            gid = atol(argv[++i]);
        } else if (strcmp(a, "--drop-caps") == 0) {
            drop_caps = true;
        } else if (strcmp(a, "--no-new-privs") == 0) {
            no_new_privs = true;
        } else if (strcmp(a, "--syscalls") == 0 && i + 1 < argc) {
            read_syscalls(argv[++i]);
        } else if (strcmp(a, "--families") == 0 && i + 1 < argc) {
            read_families(argv[++i]);
        } else if (strcmp(a, "--mdwe") == 0) {
            mdwe = true;
        } else if (strcmp(a, "--lock-personality") == 0) {
            lock_personality = true;
        } else if (strcmp(a, "--restrict-namespaces") == 0) {
            restrict_ns = true;
        } else if (strcmp(a, "--native") == 0) {
            native_only = true;
        } else if (strcmp(a, "--report-fd") == 0 && i + 1 < argc) {
            report_fd = atoi(argv[++i]);
        } else {
            fprintf(stderr, "sandbox: unknown option %s\n", a);
            return 125;
        }
    }
    if (first >= argc) {
        fprintf(stderr, "sandbox: no program given\n");
        return 125;
    }
    report = fdopen(report_fd, "w");
    if (report == NULL) {
        perror("sandbox: --report-fd");
        return 125;
    }
    if (report_fd != 2)
        fcntl(report_fd, F_SETFD, FD_CLOEXEC);
    bool filtering = have_allow_list || family_count >= 0 || mdwe || lock_personality ||
                     restrict_ns || native_only;

    int to_parent[2], to_child[2];
    if (pipe2(to_parent, O_CLOEXEC) != 0 || pipe2(to_child, O_CLOEXEC) != 0)
        fail("pipe");
    fflush(NULL);
    child = fork();
    if (child < 0)
        fail("fork");
    if (child == 0) {
        prctl(PR_SET_PDEATHSIG, SIGKILL);
        if (drop_caps) {
            for (int cap = 0; cap <= 63; cap++)
                if (prctl(PR_CAPBSET_DROP, cap, 0, 0, 0) != 0 && errno != EINVAL)
                    fail("PR_CAPBSET_DROP");
            prctl(PR_CAP_AMBIENT, PR_CAP_AMBIENT_CLEAR_ALL, 0, 0, 0);
        }
        if (gid >= 0 && (setgroups(0, NULL) != 0 || setresgid((gid_t)gid, (gid_t)gid, (gid_t)gid) != 0))
            fail("setgid");
        if (uid >= 0 && setresuid((uid_t)uid, (uid_t)uid, (uid_t)uid) != 0)
            fail("setuid");
        if ((no_new_privs || filtering) && prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0)
            fail("PR_SET_NO_NEW_PRIVS");
        int listener = -1;
        if (filtering) {
            deny_action = SECCOMP_RET_USER_NOTIF;
            build();
            struct sock_fprog fprog = {(unsigned short)len, prog};
            listener = (int)syscall(SYS_seccomp, SECCOMP_SET_MODE_FILTER,
                                    SECCOMP_FILTER_FLAG_NEW_LISTENER, &fprog);
            if (listener < 0) {
                deny_action = SECCOMP_RET_KILL_PROCESS;
                build();
                fprog.len = (unsigned short)len;
                if (syscall(SYS_seccomp, SECCOMP_SET_MODE_FILTER, 0, &fprog) != 0)
                    fail("seccomp");
            }
        }
        /* Hand the listener to the supervisor and wait until it has it:
         * the descriptor is close-on-exec. */
        if (write(to_parent[1], &listener, sizeof listener) != sizeof listener)
            fail("write");
        char ack;
        if (read(to_child[0], &ack, 1) != 1)
            _exit(125);
        execv(argv[first], argv + first);
        fail(argv[first]);
    }
    close(to_parent[1]);
    close(to_child[0]);
    struct sigaction action = {0};
    action.sa_handler = forward;
    sigaction(SIGTERM, &action, NULL);
    sigaction(SIGINT, &action, NULL);

    int remote = -1, notify_fd = -1;
    if (read(to_parent[0], &remote, sizeof remote) != sizeof remote)
        remote = -1;
    if (remote >= 0) {
        int pidfd = (int)syscall(SYS_pidfd_open, child, 0);
        notify_fd = pidfd >= 0 ? (int)syscall(SYS_pidfd_getfd, pidfd, remote, 0) : -1;
        if (notify_fd < 0)
            fprintf(stderr, "sandbox: cannot take the seccomp listener: %s\n", strerror(errno));
        if (pidfd >= 0)
            close(pidfd);
    }
    fprintf(report, "# sandbox: %s\n",
            !filtering ? "no filter"
            : notify_fd >= 0 ? "denied calls are reported (user notification)"
                             : "denied calls kill the process");
    fflush(report);
    if (write(to_child[1], "x", 1) != 1)
        fail("write");

    struct seccomp_notif_sizes sizes = {0};
    struct seccomp_notif *notif = NULL;
    struct seccomp_notif_resp *resp = NULL;
    if (notify_fd >= 0) {
        syscall(SYS_seccomp, SECCOMP_GET_NOTIF_SIZES, 0, &sizes);
        notif = calloc(1, sizes.seccomp_notif > sizeof *notif ? sizes.seccomp_notif : sizeof *notif);
        resp = calloc(1, sizes.seccomp_notif_resp > sizeof *resp ? sizes.seccomp_notif_resp
                                                                 : sizeof *resp);
    }
    int status = 0;
    for (;;) {
        pid_t done = waitpid(child, &status, notify_fd >= 0 ? WNOHANG : 0);
        if (done == child)
            break;
        if (done < 0 && errno != EINTR)
            fail("waitpid");
        if (notify_fd < 0)
            continue;
        struct pollfd p = {notify_fd, POLLIN, 0};
        int ready = poll(&p, 1, 100);
        if (ready <= 0 || !(p.revents & POLLIN)) {
            if (ready > 0 && (p.revents & (POLLHUP | POLLERR))) {
                close(notify_fd);
                notify_fd = -1; /* every filtered task is gone: wait blocking */
            }
            continue;
        }
        memset(notif, 0, sizes.seccomp_notif > sizeof *notif ? sizes.seccomp_notif : sizeof *notif);
        if (ioctl(notify_fd, SECCOMP_IOCTL_NOTIF_RECV, notif) != 0)
            continue;
        char why[160];
        int error = classify(notif, why, sizeof why);
        fprintf(report, "denied %s\n", why);
        fflush(report);
        memset(resp, 0, sizes.seccomp_notif_resp > sizeof *resp ? sizes.seccomp_notif_resp
                                                                : sizeof *resp);
        resp->id = notif->id;
        resp->error = -error;
        ioctl(notify_fd, SECCOMP_IOCTL_NOTIF_SEND, resp); /* ENOENT: the task died meanwhile */
    }
    if (WIFSIGNALED(status)) {
        fprintf(report, "# killed by signal %d%s\n", WTERMSIG(status),
                WTERMSIG(status) == SIGSYS ? " (SIGSYS: a call outside the filter)" : "");
        return 128 + WTERMSIG(status);
    }
    return WEXITSTATUS(status);
}
__SANDBOX_C__

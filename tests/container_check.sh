#!/usr/bin/env bash
# container_check: the image deploy/Dockerfile describes, built from the
# working tree with podman and run the ways deploy/ says to run it, checked
# from outside the container (HTTP on the published port, the kernel's view
# of the container's process in /proc, podman's own inspect and logs).
#
#   tests/container_check.sh     (from the repository root; `make
#                                 container-test` and .ci/run run it)
#
# Prints "ok  container/NAME" (with a "#" detail line), "FAIL container/NAME"
# (the reason indented below) or "skip container/NAME (why)" per check and
# ends with "RESULT container PASSED FAILED SKIPPED". Where the machine
# cannot run containers (no podman and no way to install it, a runtime that
# cannot start a container), every check is a skip, never a pass. Exits
# non-zero when any check failed.
#
#   base             a Debian base image named as deploy/Dockerfile's FROM
#                    (debian:12-slim: a debootstrap --variant=minbase of that
#                    release from the apt mirror this machine uses, slimmed
#                    as the official slim image is), built once per machine:
#                    taken from podman's store when it is there, else
#                    imported from build/container/debian-N-CODENAME.tar,
#                    else built and cached there. Never pulled from a registry.
#   build            `podman build --format docker` of deploy/Dockerfile with
#                    the working tree as context, --pull=never; the context
#                    left out .git, build/ and var/ (Dockerfile.dockerignore)
#   image-config     the image runs as the Dockerfile's numeric USER (not 0),
#                    keeps its HEALTHCHECK, entrypoint, cache volume and
#                    port, has no compiler, make or -dev package, and its
#                    drain (DSOND_DRAIN_DELAY + DSOND_DRAIN_SECONDS) ends
#                    before `docker stop`'s and `podman stop`'s default 10 s;
#                    reports the image size
#   The image run as README "Docker" says (`podman run -d`, the token at
#   /run/secrets/dsond_token, a content root read-only at /content, a named
#   volume at /var/lib/dsond, the port published on 127.0.0.1):
#   probes           GET /healthz and /readyz answer 200
#   unprivileged     the kernel runs dsond as the Dockerfile's uid and gid
#   token            a write without the token is 401, with a wrong one 403,
#                    with it 201; the uploaded figure answers a transform query
#   scan             /content is read-only inside; POST /v1/scan needs the
#                    token and ingests every .dsf/.duf of the mounted root
#   healthcheck      `podman healthcheck run` (the image's HEALTHCHECK,
#                    `dsond healthcheck`) exits 0, and `dsond healthcheck`
#                    against a port nobody listens on does not
#   drain            `podman stop -t DRAIN` (SIGTERM) during a slow upload:
#                    the upload completes 201, dsond logs "drained" and
#                    "stopped" and exits 0 before podman would SIGKILL it
#   persist          a new container on the same volume, without the content
#                    root, still has every file (uploaded, drained, scanned)
#   The image run as deploy/compose.yaml describes it, translated from the
#   file (its environment, volumes, secrets, user, read_only, tmpfs,
#   cap_drop, security_opt, ports, entrypoint, command, healthcheck,
#   depends_on and stop_grace_period; a key the translation does not know
#   fails compose-file rather than being ignored):
#   compose-file     the file parses, builds deploy/Dockerfile from the
#                    repository root, uses only keys the check applies
#   compose-warm     each service another depends on with
#                    service_completed_successfully ran to exit 0
#   compose-serve    the service with published ports answers the probes
#                    there and lists every content file before any scan (the
#                    warm-up filled the shared volume); its drain fits
#                    stop_grace_period
#   compose-hardening  the kernel's view of that service's dsond: the
#                    compose (or image) user, not root; a read-only root file
#                    system, no capabilities, no_new_privs, tmpfs mounts, as
#                    the file says; the content bind read-only
#   compose-token    a write without the compose secret's token is 401, with it 201
#   compose-stop     `podman stop` with stop_grace_period: exit status 0, drained
#
# Machine-specific flags, which change nothing the checks look at: runc and
# cgroupfs (no systemd as PID 1 here), `--isolation chroot` for the build,
# and the first rlimits a container starts with: podman's own, this shell's,
# or nofile=1024:4096 nproc=4096:4096 (the sandbox caps what runc may set). CONTAINER_CHECK_KEEP=1 keeps the containers, volumes and
# work directory (and says where); CONTAINER_CHECK_NETWORK=host runs the
# servers on the host's network, as where port publishing does not work.
set -u
cd "$(dirname "$0")/.." || exit 1

CHECKS=(base build image-config probes unprivileged token scan healthcheck drain persist
    compose-file compose-warm compose-serve compose-hardening compose-token compose-stop)
declare -A reported=()
passed=0
failed=0
skipped=0
ok() {
    echo "ok  container/$1"
    [ -n "${2:-}" ] && echo "     # $2"
    reported[$1]=1
    passed=$((passed + 1))
}
fail() {
    echo "FAIL container/$1"
    reported[$1]=1
    shift
    printf '%s\n' "$@" | sed 's/^/     /'
    failed=$((failed + 1))
}
skip() {
    echo "skip container/$1 ($2)"
    reported[$1]=1
    skipped=$((skipped + 1))
}
# Every check not reported yet is skipped for the reason given.
skip_rest() {
    local name
    for name in "${CHECKS[@]}"; do
        [ -n "${reported[$name]:-}" ] || skip "$name" "$1"
    done
}
finish() {
    skip_rest "not reached"
    echo "RESULT container $passed $failed $skipped"
    [ "$failed" -eq 0 ]
    exit $?
}
note() { echo "# $*"; }
now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.0f", b - a }'; }

PY=/usr/bin/python3
[ -x "$PY" ] || PY=python3
CACHE=build/container
mkdir -p "$CACHE"
WORK=$(mktemp -d "$PWD/$CACHE/run.XXXXXX")
sed -n "/^: <<'__HELPER_PY__'\$/,/^__HELPER_PY__\$/p" "$0" | sed '1d;$d' >"$WORK/helper.py"
helper() { "$PY" "$WORK/helper.py" "$@"; }
STARTED=$(now)

# ---------------------------------------------------------------- engine
# What the check needs, installed the way `make deps` installs the build's
# packages (the list is the Makefile's CONTAINER_PACKAGES), only when missing.
missing_tools() {
    local tool
    for tool in podman runc debootstrap; do command -v "$tool" >/dev/null 2>&1 || echo "$tool"; done
}
if [ -n "$(missing_tools)" ]; then
    note "installing the container tools: make container-deps"
    make --no-print-directory container-deps >"$WORK/deps.log" 2>&1 || sed 's/^/#   /' "$WORK/deps.log" | tail -n 5
fi
if [ -n "$(missing_tools)" ]; then
    skip_rest "this machine cannot run containers: $(missing_tools | tr '\n' ' ')missing and not installable here"
    finish
fi
if ! "$PY" -c 'import yaml' 2>/dev/null; then
    skip_rest "python3-yaml is missing: make deps installs it"
    finish
fi

PODMAN=(podman --runtime runc --cgroup-manager=cgroupfs)
ULIMITS=()
CONTAINERS=()
VOLUMES=()
cleanup() {
    if [ -n "${CONTAINER_CHECK_KEEP:-}" ]; then
        echo "# kept $WORK, containers ${CONTAINERS[*]:-none}, volumes ${VOLUMES[*]:-none}" >&2
        return
    fi
    [ ${#CONTAINERS[@]} -gt 0 ] && "${PODMAN[@]}" rm -f -t 0 "${CONTAINERS[@]}" >/dev/null 2>&1
    [ ${#VOLUMES[@]} -gt 0 ] && "${PODMAN[@]}" volume rm -f "${VOLUMES[@]}" >/dev/null 2>&1
    # Earlier builds' layers (labelled by this check, no longer under a tag)
    # go; the tagged image and build stage stay as the next run's layer cache.
    "${PODMAN[@]}" image prune -f --filter label=org.dsond.check=1 >/dev/null 2>&1
    rm -rf "$WORK"
}
trap cleanup EXIT
# One check at a time per machine: the images, tags and layer cache are the
# machine's, and two builds at once would only compete for the CPU.
exec 9>"${TMPDIR:-/tmp}/dsond-container-check.lock"
flock 9

if ! out=$("${PODMAN[@]}" info 2>&1 >/dev/null); then
    skip_rest "this machine cannot run containers: podman info: $(tail -n 1 <<<"$out")"
    finish
fi

# ---------------------------------------------------------------- base
mapfile -t FROMS < <(sed -n 's/^FROM[[:space:]]\{1,\}\([^[:space:]]*\).*/\1/p' deploy/Dockerfile | grep -v '^build$' | sort -u)
BASE_REF=${FROMS[0]:-}
base_version=$(sed -n 's/^debian:\([0-9]\{1,\}\)\(-slim\)\{0,1\}$/\1/p' <<<"$BASE_REF")
case $base_version in
11) codename=bullseye ;;
12) codename=bookworm ;;
13) codename=trixie ;;
*) codename="" ;;
esac
BASE_IMAGE=localhost/$BASE_REF
BASE_KEY=debian-$base_version-$codename
BASE_TAR=$CACHE/$BASE_KEY.tar

# The rootfs the official slim image is: minbase, no documentation, man
# pages or translations, apt's caches dropped after every run.
slim_rootfs() {
    local root=$1 mirror=$2 security=$3
    shift 3
    rm -f "$root/etc/apt/sources.list" "$root/etc/resolv.conf" "$root/etc/hostname"
    {
        printf 'Types: deb\nURIs: %s\nSuites: %s\nComponents: main\n' "$mirror" "$*"
        printf 'Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg\n'
        [ -n "$security" ] && printf '\nTypes: deb\nURIs: %s\nSuites: %s-security\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' \
            "$security" "$codename"
    } >"$root/etc/apt/sources.list.d/debian.sources"
    cat >"$root/etc/dpkg/dpkg.cfg.d/slim" <<'EOF'
path-exclude /usr/share/doc/*
path-include /usr/share/doc/*/copyright
path-exclude /usr/share/groff/*
path-exclude /usr/share/info/*
path-exclude /usr/share/linda/*
path-exclude /usr/share/lintian/*
path-exclude /usr/share/locale/*
path-include /usr/share/locale/locale.alias
path-exclude /usr/share/man/*
EOF
    printf 'force-unsafe-io\n' >"$root/etc/dpkg/dpkg.cfg.d/apt-speedup"
    cat >"$root/etc/apt/apt.conf.d/slim" <<'EOF'
Dir::Cache::pkgcache "";
Dir::Cache::srcpkgcache "";
DPkg::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb || true"; };
Acquire::GzipIndexes "true";
Acquire::Languages "none";
Apt::AutoRemove::SuggestsImportant "false";
EOF
    find "$root/usr/share/doc" -mindepth 1 -not -name copyright -not -type d -delete
    find "$root/usr/share/doc" -mindepth 1 -type d -empty -delete
    rm -rf "$root"/usr/share/man/* "$root"/usr/share/info/* "$root"/usr/share/groff/* "$root"/usr/share/lintian/*
    find "$root/usr/share/locale" -mindepth 1 -maxdepth 1 -not -name locale.alias -exec rm -rf {} +
    rm -rf "$root"/var/cache/apt/*.bin "$root"/var/cache/apt/archives/*.deb "$root"/var/lib/apt/lists/*
    rm -rf "$root"/var/log/* "$root"/tmp/* "$root"/var/tmp/*
}

base_check() {
    local id
    id=$("${PODMAN[@]}" image inspect --format '{{index .Labels "org.dsond.base"}}' "$BASE_IMAGE" 2>/dev/null)
    if [ "$id" = "$BASE_KEY" ]; then
        BASE_HOW="in podman's store"
        return 0
    fi
    if [ ! -s "$BASE_TAR" ]; then
        [ "$(id -u)" -eq 0 ] || { echo "debootstrap needs root"; return 2; }
        local sources mirror security suites
        sources=$(helper mirror "$codename") || { echo "no Debian mirror for $codename in /etc/apt/sources.list*"; return 2; }
        mirror=$(sed -n 's/^main \([^ ]*\).*/\1/p' <<<"$sources")
        suites=$(sed -n 's/^main [^ ]* //p' <<<"$sources")
        security=$(sed -n 's/^security \([^ ]*\).*/\1/p' <<<"$sources")
        local root=$WORK/rootfs started
        started=$(now)
        debootstrap --variant=minbase --components=main "$codename" "$root" "$mirror" >"$WORK/debootstrap.log" 2>&1 ||
            { tail -n 20 "$WORK/debootstrap.log"; return 1; }
        # shellcheck disable=SC2086
        slim_rootfs "$root" "$mirror" "$security" $suites
        tar --numeric-owner --xattrs --sort=name -C "$root" -cf "$BASE_TAR.tmp" . && mv "$BASE_TAR.tmp" "$BASE_TAR" ||
            { echo "cannot write $BASE_TAR"; return 1; }
        rm -rf "$root"
        BASE_HOW="debootstrapped from $mirror ($suites${security:+, $security}) in $(elapsed "$started") s, cached as $BASE_TAR"
    else
        BASE_HOW="imported from $BASE_TAR"
    fi
    "${PODMAN[@]}" import --quiet --change "LABEL org.dsond.base=$BASE_KEY" \
        --change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
        --change 'CMD ["bash"]' "$BASE_TAR" "$BASE_IMAGE" >"$WORK/import.log" 2>&1 ||
        { cat "$WORK/import.log"; return 1; }
}

if [ -z "$codename" ] || [ ${#FROMS[@]} -ne 1 ]; then
    fail base "deploy/Dockerfile's stages are not all FROM one debian:N[-slim] of a known release: ${FROMS[*]}"
    skip_rest "no base image"
    finish
fi
base_check >"$WORK/base.out" 2>&1
rc=$?
out=$(cat "$WORK/base.out")
case $rc in
0)
    size=$("${PODMAN[@]}" image inspect --format '{{.Size}}' "$BASE_IMAGE")
    ok base "$BASE_IMAGE ($BASE_KEY, $(awk -v s="$size" 'BEGIN { printf "%.1f MB", s / 1e6 }')): $BASE_HOW"
    ;;
2)
    skip base "$out"
    skip_rest "no base image: $out"
    finish
    ;;
*)
    fail base "$out"
    skip_rest "no base image"
    finish
    ;;
esac

# Can this machine run a container at all? If not, it says why and skips.
# podman's default rlimits, else this shell's, else the ones that worked in
# the sandbox these checks were written in (runc cannot raise a limit the
# sandbox caps, whatever the shell says).
shell_limits="nofile=$(ulimit -Sn):$(ulimit -Hn) nproc=$(ulimit -Su):$(ulimit -Hu)"
engine_ok=""
for limits in "" "${shell_limits//unlimited/-1}" "nofile=1024:4096 nproc=4096:4096"; do
    ULIMITS=()
    for limit in $limits; do ULIMITS+=(--ulimit "$limit"); done
    if out=$("${PODMAN[@]}" run --rm --network none "${ULIMITS[@]}" "$BASE_IMAGE" true 2>&1); then
        engine_ok=1
        break
    fi
done
if [ -z "$engine_ok" ]; then
    skip_rest "this machine cannot run containers: $(tail -n 1 <<<"$out")"
    finish
fi
# Published ports need the bridge network; without it the server
# containers share the host's network and listen on a loopback port.
free_port() { "$PY" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
NETWORK=${CONTAINER_CHECK_NETWORK:-bridge}
if [ "$NETWORK" = bridge ] && ! "${PODMAN[@]}" run --rm -p "127.0.0.1:$(free_port):9" "${ULIMITS[@]}" "$BASE_IMAGE" true >/dev/null 2>&1; then
    NETWORK=host
fi
note "engine: $(podman --version), runc $(runc --version | sed -n 's/^runc version //p'), $NETWORK network, rlimits ${limits:-as podman sets them}"

# ---------------------------------------------------------------- build
IMAGE=localhost/dsond-check:latest
BUILD_STAGE=localhost/dsond-check:build
BUILD_LOG=$CACHE/build.log
build_check() {
    local commit
    commit=$(git rev-parse --short HEAD 2>/dev/null || echo unknown)
    local -a build=("${PODMAN[@]}" build --format docker --isolation chroot --network host --pull=never
        -f deploy/Dockerfile --label org.dsond.check=1 --build-arg "DSOND_COMMIT=$commit")
    # The build stage gets a tag of its own so that the cleanup keeps its
    # layers (the toolchain) as the next run's cache.
    { "${build[@]}" --target build -t "$BUILD_STAGE" . && "${build[@]}" -t "$IMAGE" .; } >"$BUILD_LOG" 2>&1 ||
        { tail -n 30 "$BUILD_LOG"; return 1; }
    # The context is the sources only: podman, like BuildKit, reads
    # deploy/Dockerfile.dockerignore (build/ holds this check's cache).
    local leaked
    leaked=$("${PODMAN[@]}" run --rm --network none "${ULIMITS[@]}" --entrypoint '["/bin/sh","-c"]' "$BUILD_STAGE" \
        'for p in /src/.git /src/build/container /src/var; do [ -e $p ] && echo $p; done; true' 2>&1)
    [ -z "$leaked" ] || { echo "the build context held what deploy/Dockerfile.dockerignore leaves out: $leaked"; return 1; }
}
started=$(now)
if out=$(build_check 2>&1); then
    ok build "$IMAGE from the working tree in $(elapsed "$started") s (log: $BUILD_LOG)"
else
    fail build "$out"
    skip_rest "no image"
    finish
fi

# ---------------------------------------------------------------- image
inspect_image() { "${PODMAN[@]}" image inspect --format "$1" "$IMAGE"; }
image_env() { inspect_image '{{range .Config.Env}}{{println .}}{{end}}' | sed -n "s/^$1=//p"; }
DOCKERFILE_USER=$(sed -n 's/^USER[[:space:]]\{1,\}\([^[:space:]]*\).*/\1/p' deploy/Dockerfile | tail -n 1)
IMAGE_UID=${DOCKERFILE_USER%%:*}
IMAGE_GID=${DOCKERFILE_USER#*:}
[ "$IMAGE_GID" = "$DOCKERFILE_USER" ] && IMAGE_GID=$IMAGE_UID
DRAIN=$(($(image_env DSOND_DRAIN_DELAY || echo 0) + $(image_env DSOND_DRAIN_SECONDS || echo 10)))
IMAGE_SIZE=$(inspect_image '{{.Size}}')
BASE_SIZE=$("${PODMAN[@]}" image inspect --format '{{.Size}}' "$BASE_IMAGE")
mb() { awk -v s="$1" 'BEGIN { printf "%.1f MB", s / 1e6 }'; }
image_check() {
    local bad=0 value
    case $IMAGE_UID in '' | *[!0-9]* | 0) echo "the Dockerfile's USER is not a numeric non-root uid: $DOCKERFILE_USER"; bad=1 ;; esac
    value=$(inspect_image '{{.Config.User}}')
    [ "$value" = "$DOCKERFILE_USER" ] || { echo "image user \"$value\", Dockerfile USER $DOCKERFILE_USER"; bad=1; }
    value=$(inspect_image '{{json .HealthCheck}}' 2>/dev/null)
    helper json-get Test <<<"$value" | grep -qx '\["CMD", "/usr/local/bin/dsond", "healthcheck"\]' ||
        { echo "the image's health check is not dsond healthcheck: $value"; bad=1; }
    value=$(inspect_image '{{json .Config.Entrypoint}} {{json .Config.Cmd}}')
    [ "$value" = '["/usr/local/bin/dsond"] ["serve"]' ] || { echo "entrypoint and command: $value"; bad=1; }
    inspect_image '{{json .Config.Volumes}}' | grep -q '"/var/lib/dsond"' || { echo "no volume at /var/lib/dsond"; bad=1; }
    inspect_image '{{json .Config.ExposedPorts}}' | grep -q '"8080/tcp"' || { echo "port 8080 is not exposed"; bad=1; }
    [ "$DRAIN" -lt 10 ] || { echo "DSOND_DRAIN_DELAY + DSOND_DRAIN_SECONDS = $DRAIN s: a plain docker stop (10 s) kills dsond mid-drain"; bad=1; }
    value=$("${PODMAN[@]}" run --rm --network none "${ULIMITS[@]}" --no-healthcheck --entrypoint '["/bin/sh","-c"]' "$IMAGE" \
        'for t in cc gcc make pkg-config; do command -v $t; done; dpkg-query -W -f "\${Package}\n" | grep -- "-dev\$"; true' 2>&1)
    [ -z "$value" ] || { echo "the runtime image has build tools: $value"; bad=1; }
    return $bad
}
if out=$(image_check 2>&1); then
    ok image-config "size $(mb "$IMAGE_SIZE") (the base $(mb "$BASE_SIZE"); dsond, its documentation and runtime libraries $(mb $((IMAGE_SIZE - BASE_SIZE)))); user $DOCKERFILE_USER; drain $DRAIN s"
else
    fail image-config "$out"
fi

# ---------------------------------------------------------------- helpers
# The content root: the fixture library, readable by the container user.
CONTENT=$WORK/content
cp -r tests/fixtures/library "$CONTENT"
chmod -R a+rX "$CONTENT"
# The content root's DSON files as content paths, one a line.
content_paths() { (cd "$CONTENT" && find . -type f \( -iname '*.dsf' -o -iname '*.duf' \) | sed 's/^\.//'); }
CONTENT_FILES=$(content_paths | wc -l)
# The token: one line of hex, readable by the container user only.
TOKEN_FILE=$WORK/dsond_token
(umask 077 && head -c 32 /dev/urandom | od -An -tx1 | tr -d ' \n' >"$TOKEN_FILE")
TOKEN=$(cat "$TOKEN_FILE")
if [ "$(id -u)" -eq 0 ]; then
    chown "$IMAGE_UID:$IMAGE_GID" "$TOKEN_FILE"
else
    "${PODMAN[@]}" unshare chown "$IMAGE_UID:$IMAGE_GID" "$TOKEN_FILE"
fi
chmod 0755 "$WORK"
SUFFIX=$$

# status METHOD URL [curl args...]: the HTTP status, 000 when nothing answered.
status() {
    local method=$1 url=$2
    shift 2
    curl -s -o "$WORK/body" -w '%{http_code}' -X "$method" "$@" "$url" 2>/dev/null || true
}
# wait_ready CONTAINER URL: /readyz answers 200, or the container is gone.
wait_ready() {
    local i
    for i in $(seq 1 300); do
        [ "$(status GET "$2/readyz")" = 200 ] && return 0
        [ "$("${PODMAN[@]}" inspect --format '{{.State.Running}}' "$1" 2>/dev/null)" = true ] || break
        sleep 0.1
    done
    echo "$1 is not ready at $2:"
    "${PODMAN[@]}" logs "$1" 2>&1 | tail -n 10
    return 1
}
container_pid() { "${PODMAN[@]}" inspect --format '{{.State.Pid}}' "$1"; }
# The options of the mount at $2 in the container whose main process is $1.
mount_options() { awk -v target="$2" '$5 == target { print $6 }' "/proc/$1/mountinfo" | tail -n 1; }
mount_fstype() { awk -v target="$2" '$5 == target { for (i = 7; i <= NF; i++) if ($i == "-") { print $(i + 1); exit } }' "/proc/$1/mountinfo"; }
has_option() { tr ',' '\n' <<<"$1" | grep -qx "$2"; }
# Content paths in the cache, one a line.
listed_files() { curl -s "$1/v1/files?limit=1000" | helper files; }
FIGURE=/v1/files/data/dsond/Demo/DemoFigure.dsf
transform_status() {
    status GET "$1/v1/transforms" -G --data-urlencode 'figure=/data/dsond/Demo/DemoFigure.dsf#DemoFigure' \
        --data-urlencode 'l_upperarm?rotation/z=45'
}
# stop_check CONTAINER TIMEOUT: podman stop, then exit status 0 and the
# shutdown's log lines.
stop_check() {
    "${PODMAN[@]}" stop -t "$2" "$1" >/dev/null 2>&1
    local code
    code=$("${PODMAN[@]}" inspect --format '{{.State.ExitCode}}' "$1")
    [ "$code" = 0 ] || { echo "$1 exited $code after podman stop -t $2 (137: killed at the timeout)"; "${PODMAN[@]}" logs "$1" 2>&1 | tail -n 5; return 1; }
    local msg
    for msg in drained stopped; do
        "${PODMAN[@]}" logs "$1" 2>/dev/null | grep -q "\"msg\":\"$msg\"" || { echo "$1 did not log \"$msg\""; return 1; }
    done
}

# ---------------------------------------------------------------- the image as README "Docker" runs it
VOLUME=dsond-check-$SUFFIX-cache
VOLUMES+=("$VOLUME")
PORT=$(free_port)
BASE_URL=http://127.0.0.1:$PORT
if [ "$NETWORK" = bridge ]; then
    NET=(-p "127.0.0.1:$PORT:8080")
else
    NET=(--network host -e "DSOND_LISTEN=127.0.0.1:$PORT")
fi
# run_direct NAME [OPTION]...: the image as an operator runs it, detached.
run_direct() {
    local name=$1
    shift
    "${PODMAN[@]}" run -d --name "$name" "${ULIMITS[@]}" "${NET[@]}" \
        -v "$TOKEN_FILE:/run/secrets/dsond_token:ro" -v "$VOLUME:/var/lib/dsond" "$@" "$IMAGE" \
        >"$WORK/$name.id" 2>"$WORK/$name.err" ||
        { cat "$WORK/$name.err"; return 1; }
    wait_ready "$name" "$BASE_URL"
}
DIRECT=dsond-check-$SUFFIX-direct
CONTAINERS+=("$DIRECT" "$DIRECT-2")
if ! out=$(run_direct "$DIRECT" -v "$CONTENT:/content:ro" 2>&1); then
    fail probes "$out"
    for name in unprivileged token scan healthcheck drain persist; do skip "$name" "the container did not start"; done
else
    probes_check() {
        local code
        for path in /healthz /readyz; do
            code=$(status GET "$BASE_URL$path")
            [ "$code" = 200 ] || { echo "GET $path: $code"; return 1; }
        done
    }
    if out=$(probes_check 2>&1); then ok probes "$BASE_URL"; else fail probes "$out"; fi

    PID=$(container_pid "$DIRECT")
    unprivileged_check() {
        local proc
        [ "${PID:-0}" != 0 ] || { echo "$DIRECT is not running"; return 1; }
        proc=$(cat "/proc/$PID/status") || return 1
        grep -q '^Name:[[:space:]]*dsond$' <<<"$proc" || { echo "the container's process is not dsond"; return 1; }
        grep -Eq "^Uid:[[:space:]]+$IMAGE_UID[[:space:]]+$IMAGE_UID[[:space:]]+$IMAGE_UID[[:space:]]+$IMAGE_UID$" <<<"$proc" ||
            { echo "dsond does not run as uid $IMAGE_UID:"; grep '^Uid:' <<<"$proc"; return 1; }
        grep -Eq "^Gid:[[:space:]]+$IMAGE_GID[[:space:]]+$IMAGE_GID[[:space:]]+$IMAGE_GID[[:space:]]+$IMAGE_GID$" <<<"$proc" ||
            { echo "dsond does not run as gid $IMAGE_GID:"; grep '^Gid:' <<<"$proc"; return 1; }
    }
    if out=$(unprivileged_check 2>&1); then ok unprivileged "uid $IMAGE_UID gid $IMAGE_GID (/proc/$PID/status)"; else fail unprivileged "$out"; fi

    token_check() {
        local code
        code=$(status PUT "$BASE_URL$FIGURE" -T deploy/demo/DemoFigure.dsf)
        [ "$code" = 401 ] || { echo "PUT without the token: $code"; return 1; }
        code=$(status PUT "$BASE_URL$FIGURE" -T deploy/demo/DemoFigure.dsf -H "Authorization: Bearer x$TOKEN")
        [ "$code" = 403 ] || { echo "PUT with a wrong token: $code"; return 1; }
        code=$(status PUT "$BASE_URL$FIGURE" -T deploy/demo/DemoFigure.dsf -H "Authorization: Bearer $TOKEN")
        [ "$code" = 201 ] || { echo "PUT with the token: $code"; cat "$WORK/body"; return 1; }
        code=$(transform_status "$BASE_URL")
        [ "$code" = 200 ] || { echo "GET /v1/transforms: $code"; cat "$WORK/body"; return 1; }
    }
    if out=$(token_check 2>&1); then ok token "401 without, 403 wrong, 201 with; the transform query 200"; else fail token "$out"; fi

    scan_check() {
        local options code state i
        options=$(mount_options "$PID" /content)
        has_option "$options" ro || { echo "/content is mounted \"$options\", not read-only"; return 1; }
        code=$(status POST "$BASE_URL/v1/scan")
        [ "$code" = 401 ] || { echo "POST /v1/scan without the token: $code"; return 1; }
        code=$(status POST "$BASE_URL/v1/scan" -H "Authorization: Bearer $TOKEN")
        [ "$code" = 202 ] || { echo "POST /v1/scan: $code"; cat "$WORK/body"; return 1; }
        for i in $(seq 1 300); do
            state=$(curl -s "$BASE_URL/v1/scan" | helper json-get state)
            [ "$state" = done ] || [ "$state" = failed ] && break
            sleep 0.1
        done
        curl -s "$BASE_URL/v1/scan" >"$WORK/scan.json"
        [ "$state" = done ] || { echo "the scan ended \"$state\""; cat "$WORK/scan.json"; return 1; }
        # A file another one needs is ingested on demand while the scan runs
        # and then counts as unchanged: every file counts, none failed, and
        # every one is in the cache afterwards.
        local total failures missing
        total=$(helper json-get files_total <"$WORK/scan.json")
        failures=$(helper json-get files_failed <"$WORK/scan.json")
        [ "$total" = "$CONTENT_FILES" ] && [ "$failures" = 0 ] ||
            { echo "the scan found $total of $CONTENT_FILES files, $failures failed:"; cat "$WORK/scan.json"; return 1; }
        missing=$(content_paths | grep -vxF -f <(listed_files "$BASE_URL"))
        [ -z "$missing" ] || { echo "after the scan the cache lacks:"; echo "$missing"; return 1; }
    }
    if out=$(scan_check 2>&1); then ok scan "$CONTENT_FILES files from /content (mounted read-only)"; else fail scan "$out"; fi

    healthcheck_check() {
        local out
        out=$("${PODMAN[@]}" healthcheck run "$DIRECT" 2>&1) || { echo "podman healthcheck run: $out"; return 1; }
        out=$("${PODMAN[@]}" inspect --format '{{.State.Health.Status}}' "$DIRECT")
        [ "$out" = healthy ] || { echo "health status \"$out\""; return 1; }
        if out=$("${PODMAN[@]}" exec "$DIRECT" /usr/local/bin/dsond healthcheck --listen 127.0.0.1:1 2>&1); then
            echo "dsond healthcheck against a closed port exits 0: $out"
            return 1
        fi
    }
    if out=$(healthcheck_check 2>&1); then ok healthcheck "healthy; nonzero against a closed port"; else fail healthcheck "$out"; fi

    SLOW=/v1/files/data/dsond/Check/Slow.dsf
    drain_check() {
        local marker=$WORK/slow.started body=$WORK/slow.dsf
        # The demo figure with 256 KiB of trailing white space, sent slowly.
        { cat deploy/demo/DemoFigure.dsf; head -c 262144 /dev/zero | tr '\0' ' '; } >"$body"
        helper slow-upload "$PORT" "$SLOW" "$TOKEN_FILE" "$body" "$marker" >"$WORK/slow.out" 2>&1 &
        local upload=$! i
        for i in $(seq 1 300); do [ -e "$marker" ] && break; sleep 0.1; done
        [ -e "$marker" ] || { echo "the slow upload did not start:"; cat "$WORK/slow.out"; return 1; }
        local result=0
        stop_check "$DIRECT" "$DRAIN" || result=1
        wait "$upload"
        local answer
        answer=$(cat "$WORK/slow.out")
        [ "$answer" = 201 ] || { echo "the upload in flight at SIGTERM: $answer"; result=1; }
        return $result
    }
    started=$(now)
    if out=$(drain_check 2>&1); then
        ok drain "the upload in flight finished 201; exit 0 $(elapsed "$started") s after podman stop -t $DRAIN"
    else
        fail drain "$out"
    fi

    persist_check() {
        run_direct "$DIRECT-2" || return 1
        local want have
        want=$(printf '%s\n' "${FIGURE#/v1/files}" "${SLOW#/v1/files}"; content_paths)
        have=$(listed_files "$BASE_URL")
        [ "$(sort <<<"$want")" = "$(sort <<<"$have")" ] || {
            echo "after a new container on the volume the cache has:"; echo "$have"; echo "expected:"; echo "$want"; return 1; }
        [ "$(transform_status "$BASE_URL")" = 200 ] || { echo "GET /v1/transforms: $(cat "$WORK/body")"; return 1; }
        "${PODMAN[@]}" stop -t "$DRAIN" "$DIRECT-2" >/dev/null 2>&1
    }
    if out=$(persist_check 2>&1); then ok persist "$((CONTENT_FILES + 2)) files in volume $VOLUME"; else fail persist "$out"; fi
fi

# ---------------------------------------------------------------- the image as deploy/compose.yaml runs it
COMPOSE=deploy/compose.yaml
PROJECT=dsond-check-$SUFFIX
COMPOSE_PORT=$(free_port)
# The variables compose.yaml interpolates, pointed at this run's files.
export DSOND_CONTENT_DIR=$CONTENT DSOND_TOKEN_PATH=$TOKEN_FILE DSOND_PORT=$COMPOSE_PORT
if ! helper compose "$COMPOSE" "$PROJECT" "$IMAGE" "$PWD" "$NETWORK" >"$WORK/compose.plan" 2>"$WORK/compose.err"; then
    fail compose-file "$(cat "$WORK/compose.err")"
    skip_rest "$COMPOSE is not translated"
    finish
fi
ok compose-file "services: $(sed -n 's/^service //p' "$WORK/compose.plan" | tr '\n' ' ')"
sed -n 's/^note /# compose: /p' "$WORK/compose.plan"

# The plan: per service, in dependency order, "service NAME", then "arg",
# "cmd", "volume", "mkdir", "oneshot", "stop_timeout", "url", "user",
# "read_only", "tmpfs", "cap_drop_all", "no_new_privileges" lines.
declare -A ARGS=() CMDS=() ONESHOT=() STOP_TIMEOUT=() URL=() USER_OF=() READ_ONLY=() TMPFS=() CAP_DROP_ALL=() NNP=()
SERVICES=()
while IFS= read -r line; do
    key=${line%% *}
    value=${line#* }
    case $key in
    service) service=$value; SERVICES+=("$service") ;;
    arg) ARGS[$service]+="$value"$'\n' ;;
    cmd) CMDS[$service]+="$value"$'\n' ;;
    volume) VOLUMES+=("$value") ;;
    mkdir) mkdir -p "$value" ;;
    oneshot) ONESHOT[$service]=1 ;;
    stop_timeout) STOP_TIMEOUT[$service]=$value ;;
    url) URL[$service]=$value ;;
    user) USER_OF[$service]=$value ;;
    read_only) READ_ONLY[$service]=1 ;;
    tmpfs) TMPFS[$service]+="$value"$'\n' ;;
    cap_drop_all) CAP_DROP_ALL[$service]=1 ;;
    no_new_privileges) NNP[$service]=1 ;;
    esac
done <"$WORK/compose.plan"

# compose_run SERVICE: podman run with the plan's arguments.
compose_run() {
    local name=$PROJECT-$1-1
    local -a args cmd
    mapfile -t args <<<"${ARGS[$1]%$'\n'}"
    [ -n "${CMDS[$1]:-}" ] && mapfile -t cmd <<<"${CMDS[$1]%$'\n'}" || cmd=()
    [ -z "${ARGS[$1]:-}" ] && args=()
    "${PODMAN[@]}" run -d --name "$name" "${ULIMITS[@]}" "${args[@]}" "$IMAGE" "${cmd[@]}" >"$WORK/$name.id" 2>"$WORK/$name.err" ||
        { cat "$WORK/$name.err"; return 1; }
}
SERVER=""
warm_out=""
for service in "${SERVICES[@]}"; do
    name=$PROJECT-$service-1
    CONTAINERS+=("$name")
    if ! out=$(compose_run "$service" 2>&1); then
        warm_out+="$service: podman run failed: $out"$'\n'
        continue
    fi
    if [ -n "${ONESHOT[$service]:-}" ]; then
        code=$("${PODMAN[@]}" wait "$name" 2>/dev/null)
        [ "$code" = 0 ] || warm_out+="$service exited $code:"$'\n'"$("${PODMAN[@]}" logs "$name" 2>&1 | tail -n 10)"$'\n'
        ran_oneshot+="$service "
    elif [ -n "${URL[$service]:-}" ]; then
        SERVER=$service
    fi
done
if [ -z "${ran_oneshot:-}" ]; then
    skip compose-warm "no service waits for another to complete"
elif [ -z "$warm_out" ]; then
    ok compose-warm "${ran_oneshot}exited 0"
else
    fail compose-warm "$warm_out"
fi

if [ -z "$SERVER" ]; then
    fail compose-serve "no service with published ports ran: ${warm_out:-none in $COMPOSE}"
    skip_rest "no compose server"
    finish
fi
NAME=$PROJECT-$SERVER-1
CURL_BASE=${URL[$SERVER]}
serve_check() {
    wait_ready "$NAME" "$CURL_BASE" || return 1
    local code path
    for path in /healthz /readyz; do
        code=$(status GET "$CURL_BASE$path")
        [ "$code" = 200 ] || { echo "GET $path: $code"; return 1; }
    done
    local want have
    want=$(content_paths | sort)
    have=$(listed_files "$CURL_BASE" | sort)
    [ "$want" = "$have" ] || { echo "before any scan the cache has:"; echo "$have"; echo "expected the content root's:"; echo "$want"; return 1; }
    local drain grace=${STOP_TIMEOUT[$SERVER]:-10}
    drain=$("${PODMAN[@]}" exec "$NAME" /bin/sh -c 'echo $((${DSOND_DRAIN_DELAY:-0} + ${DSOND_DRAIN_SECONDS:-10}))')
    [ "$drain" -lt "$grace" ] || { echo "the drain ($drain s) does not end before stop_grace_period ($grace s)"; return 1; }
}
if out=$(serve_check 2>&1); then
    ok compose-serve "$SERVER at $CURL_BASE: $CONTENT_FILES files warmed into the volume"
else
    fail compose-serve "$out"
fi

hardening_check() {
    local pid proc bad=0 options
    pid=$(container_pid "$NAME")
    [ "${pid:-0}" != 0 ] || { echo "$NAME is not running"; return 1; }
    proc=$(cat "/proc/$pid/status") || return 1
    local user=${USER_OF[$SERVER]:-$DOCKERFILE_USER} uid gid
    uid=${user%%:*}
    gid=${user#*:}
    [ "$gid" = "$user" ] && gid=$uid
    case $uid in '' | *[!0-9]* | 0) echo "the service's user \"$user\" is not a numeric non-root uid"; bad=1 ;; esac
    grep -Eq "^Uid:[[:space:]]+$uid[[:space:]]+$uid[[:space:]]+$uid[[:space:]]+$uid$" <<<"$proc" ||
        { echo "dsond does not run as uid $uid: $(grep '^Uid:' <<<"$proc")"; bad=1; }
    grep -Eq "^Gid:[[:space:]]+$gid[[:space:]]" <<<"$proc" || { echo "dsond does not run as gid $gid: $(grep '^Gid:' <<<"$proc")"; bad=1; }
    options=$(mount_options "$pid" /)
    if [ -n "${READ_ONLY[$SERVER]:-}" ]; then
        has_option "$options" ro || { echo "read_only: the root file system is mounted \"$options\""; bad=1; }
    fi
    if [ -n "${CAP_DROP_ALL[$SERVER]:-}" ]; then
        grep -Eq '^CapEff:[[:space:]]+0+$' <<<"$proc" && grep -Eq '^CapBnd:[[:space:]]+0+$' <<<"$proc" ||
            { echo "cap_drop ALL: $(grep -E '^Cap(Eff|Bnd):' <<<"$proc" | tr '\n' ' ')"; bad=1; }
    fi
    if [ -n "${NNP[$SERVER]:-}" ]; then
        grep -Eq '^NoNewPrivs:[[:space:]]+1$' <<<"$proc" || { echo "no-new-privileges: $(grep '^NoNewPrivs:' <<<"$proc")"; bad=1; }
    fi
    local target
    while IFS= read -r target; do
        [ -n "$target" ] || continue
        [ "$(mount_fstype "$pid" "$target")" = tmpfs ] || { echo "tmpfs $target is not a tmpfs mount"; bad=1; }
    done <<<"${TMPFS[$SERVER]:-}"
    options=$(mount_options "$pid" /content)
    has_option "$options" ro || { echo "/content is mounted \"$options\""; bad=1; }
    return $bad
}
if out=$(hardening_check 2>&1); then
    ok compose-hardening "user ${USER_OF[$SERVER]:-$DOCKERFILE_USER}${READ_ONLY[$SERVER]:+, read-only root}${CAP_DROP_ALL[$SERVER]:+, no capabilities}${NNP[$SERVER]:+, no_new_privs}"
else
    fail compose-hardening "$out"
fi

compose_token_check() {
    local code
    code=$(status PUT "$CURL_BASE$FIGURE" -T deploy/demo/DemoFigure.dsf)
    [ "$code" = 401 ] || { echo "PUT without the token: $code"; return 1; }
    code=$(status PUT "$CURL_BASE$FIGURE" -T deploy/demo/DemoFigure.dsf -H "Authorization: Bearer $TOKEN")
    [ "$code" = 201 ] || { echo "PUT with the secret's token: $code"; cat "$WORK/body"; return 1; }
}
if out=$(compose_token_check 2>&1); then ok compose-token "401 without, 201 with the secret's token"; else fail compose-token "$out"; fi

started=$(now)
if out=$(stop_check "$NAME" "${STOP_TIMEOUT[$SERVER]:-10}" 2>&1); then
    ok compose-stop "exit 0 $(elapsed "$started") s after podman stop -t ${STOP_TIMEOUT[$SERVER]:-10}"
else
    fail compose-stop "$out"
fi

note "container check: $(elapsed "$STARTED") s; image $(mb "$IMAGE_SIZE")"
finish

# The Python helper, written to the work directory by the line near the top
# (a here-document, so that bash never reads it as commands).
: <<'__HELPER_PY__'
"""container_check's helper: apt sources, JSON fields, compose translation, a slow upload."""
import glob
import json
import os
import re
import shlex
import socket
import sys
import time


def mirror(release):
    """Prints "main URI SUITE..." and "security URI" for the release, from /etc/apt/sources.list*."""
    entries = []  # (uris, suites, components)
    one_line = ["/etc/apt/sources.list"] + sorted(glob.glob("/etc/apt/sources.list.d/*.list"))
    for path in one_line:
        try:
            lines = open(path, encoding="utf-8").read().splitlines()
        except OSError:
            continue
        for line in lines:
            line = line.split("#", 1)[0].strip()
            line = re.sub(r"\[[^\]]*\]", " ", line)
            words = line.split()
            if len(words) >= 3 and words[0] == "deb":
                entries.append(([words[1]], [words[2]], words[3:]))
    for path in sorted(glob.glob("/etc/apt/sources.list.d/*.sources")):
        try:
            text = open(path, encoding="utf-8").read()
        except OSError:
            continue
        for stanza in re.split(r"\n\s*\n", text):
            fields = {}
            for line in stanza.splitlines():
                if line.startswith("#") or ":" not in line:
                    continue
                key, value = line.split(":", 1)
                fields[key.strip().lower()] = value.split()
            if "deb" not in fields.get("types", []) or fields.get("enabled", ["yes"])[0] == "no":
                continue
            entries.append((fields.get("uris", []), fields.get("suites", []), fields.get("components", [])))
    main = security = None
    for uris, suites, components in entries:
        if "main" not in components or not uris:
            continue
        if main is None and release in suites:
            mine = [s for s in suites if s == release or (s.startswith(release + "-") and s != release + "-security")]
            main = (uris[0], mine)
        if security is None and release + "-security" in suites:
            security = uris[0]
    if main is None:
        return 1
    print("main", main[0], " ".join(main[1]))
    if security:
        print("security", security)
    return 0


def json_get(key):
    """Prints one top-level field of the JSON document on stdin (lists and objects as JSON)."""
    try:
        value = json.load(sys.stdin).get(key)
    except (ValueError, AttributeError):
        return 1
    if isinstance(value, (list, dict)):
        print(json.dumps(value))
    elif value is not None:
        print(value)
    return 0


def files():
    """Prints the content paths of a GET /v1/files answer on stdin."""
    try:
        doc = json.load(sys.stdin)
    except ValueError:
        return 1
    items = doc.get("files", doc.get("items", [])) if isinstance(doc, dict) else doc
    for item in items:
        print(item.get("path") if isinstance(item, dict) else item)
    return 0


class Unsupported(Exception):
    pass


def interpolate(value):
    """Compose's variable substitution: $$, ${VAR}, ${VAR:-default}, ${VAR-default}, $VAR."""
    pattern = re.compile(r"\$(?:(\$)|\{([A-Za-z_][A-Za-z0-9_]*)(?:(:?-)([^}]*))?\}|([A-Za-z_][A-Za-z0-9_]*))")

    def substitute(match):
        if match.group(1):
            return "$"
        name = match.group(2) or match.group(5)
        operator, default = match.group(3), match.group(4)
        current = os.environ.get(name)
        if operator == ":-" and not current:
            return default
        if operator == "-" and current is None:
            return default
        if current is None:
            raise Unsupported("${%s} is not set" % name)
        return current

    if isinstance(value, str):
        return pattern.sub(substitute, value)
    if isinstance(value, list):
        return [interpolate(v) for v in value]
    if isinstance(value, dict):
        return {k: interpolate(v) for k, v in value.items()}
    return value


def seconds(duration):
    """A compose duration ("30s", "1m30s", "1h", or a number of seconds) in whole seconds."""
    if isinstance(duration, (int, float)):
        return int(duration)
    total, rest = 0.0, duration.strip()
    units = {"h": 3600, "m": 60, "s": 1, "ms": 0.001, "us": 1e-6}
    for number, unit in re.findall(r"([0-9.]+)(ms|us|h|m|s)", rest):
        total += float(number) * units[unit]
    if not re.fullmatch(r"(?:[0-9.]+(?:ms|us|h|m|s))+", rest):
        raise Unsupported("duration %r" % duration)
    return int(total)


SERVICE_KEYS = {"image", "build", "entrypoint", "command", "environment", "volumes", "healthcheck",
                "read_only", "cap_drop", "cap_add", "security_opt", "depends_on", "ports", "secrets",
                "tmpfs", "restart", "stop_grace_period", "user"}


def translate(path, project, image, root, network):
    """Prints the plan container_check.sh runs: per service in dependency order, podman run arguments and facts."""
    base = os.path.dirname(os.path.abspath(path))
    import yaml
    doc = interpolate(yaml.safe_load(open(path, encoding="utf-8")))
    unknown = set(doc) - {"name", "services", "volumes", "secrets"}
    if unknown:
        raise Unsupported("top-level keys the check does not apply: %s" % ", ".join(sorted(unknown)))
    services = doc.get("services") or {}
    top_volumes = doc.get("volumes") or {}
    top_secrets = doc.get("secrets") or {}
    out = []

    def emit(kind, value):
        value = str(value)
        if "\n" in value:
            raise Unsupported("a value with a newline: %r" % value)
        out.append("%s %s" % (kind, value))

    def host_path(source):
        return os.path.normpath(os.path.join(base, os.path.expanduser(source)))

    def depends_on(service):
        depends = (service or {}).get("depends_on") or {}
        return depends if isinstance(depends, dict) else {name: {} for name in depends}

    oneshots = set()
    for name, service in services.items():
        for dependency, spec in depends_on(service).items():
            condition = (spec or {}).get("condition", "service_started")
            if condition != "service_completed_successfully":
                raise Unsupported("services.%s.depends_on.%s: condition %s" % (name, dependency, condition))
            if dependency not in services:
                raise Unsupported("services.%s.depends_on: no service %s" % (name, dependency))
            oneshots.add(dependency)
    order, seen = [], set()

    def visit(name, trail=()):
        if name in seen:
            return
        if name in trail:
            raise Unsupported("depends_on cycle through %s" % name)
        for dependency in depends_on(services[name]):
            visit(dependency, trail + (name,))
        seen.add(name)
        order.append(name)

    for name in services:
        visit(name)
    images = set()
    for name in order:
        service = services[name] or {}
        where = "services.%s" % name
        unknown = set(service) - SERVICE_KEYS
        if unknown:
            raise Unsupported("%s: keys the check does not apply: %s" % (where, ", ".join(sorted(unknown))))
        emit("service", name)
        if "image" in service:
            images.add(service["image"])
        build = service.get("build")
        if build is not None:
            context = build if isinstance(build, str) else build.get("context", ".")
            dockerfile = "Dockerfile" if isinstance(build, str) else build.get("dockerfile", "Dockerfile")
            extra = set() if isinstance(build, str) else set(build) - {"context", "dockerfile"}
            if extra:
                raise Unsupported("%s.build: keys the check does not apply: %s" % (where, ", ".join(sorted(extra))))
            context = host_path(context)
            if context != os.path.abspath(root):
                raise Unsupported("%s.build.context is %s, not the repository root" % (where, context))
            if os.path.normpath(os.path.join(context, dockerfile)) != os.path.join(os.path.abspath(root), "deploy/Dockerfile"):
                raise Unsupported("%s.build.dockerfile is %s, not deploy/Dockerfile" % (where, dockerfile))
            emit("note", "%s builds deploy/Dockerfile: runs the image just built (%s) for %s" % (
                name, image, service.get("image", "it")))
        elif "image" not in service:
            raise Unsupported("%s: neither image nor build" % where)
        entrypoint = service.get("entrypoint")
        if entrypoint is not None:
            if isinstance(entrypoint, str):
                entrypoint = shlex.split(entrypoint)
            emit("arg", "--entrypoint=" + json.dumps(entrypoint))
        command = service.get("command")
        if command is not None:
            for word in shlex.split(command) if isinstance(command, str) else command:
                emit("cmd", word)
        environment = service.get("environment") or {}
        if isinstance(environment, list):
            environment = dict(item.split("=", 1) if "=" in item else (item, None) for item in environment)
        for key, value in environment.items():
            if value is None:
                value = os.environ.get(key)
                if value is None:
                    continue
            if isinstance(value, bool):
                value = "true" if value else "false"
            if key == "DSOND_LISTEN" and network == "host":
                emit("note", "%s: %s=%s replaced by the published port (no bridge network here)" % (name, key, value))
                continue
            emit("arg", "--env=%s=%s" % (key, value))
        for volume in service.get("volumes") or []:
            if isinstance(volume, str):
                parts = volume.split(":")
                source, target = parts[0], parts[1]
                volume = {"type": "bind" if source.startswith((".", "/", "~")) else "volume",
                          "source": source, "target": target, "read_only": "ro" in parts[2:]}
            kind, source, target = volume.get("type"), volume.get("source"), volume.get("target")
            extra = set(volume) - {"type", "source", "target", "read_only", "bind", "volume"}
            if extra or kind not in ("bind", "volume"):
                raise Unsupported("%s.volumes: %s" % (where, volume))
            ro = ",ro=true" if volume.get("read_only") else ""
            if kind == "bind":
                source = host_path(source)
                if (volume.get("bind") or {}).get("create_host_path"):
                    emit("mkdir", source)
                emit("arg", "--mount=type=bind,source=%s,target=%s%s" % (source, target, ro))
            else:
                if source not in top_volumes:
                    raise Unsupported("%s.volumes: %s is not a top-level volume" % (where, source))
                named = "%s_%s" % (project, source)
                emit("volume", named)
                emit("arg", "--mount=type=volume,source=%s,target=%s%s" % (named, target, ro))
        for secret in service.get("secrets") or []:
            source = secret if isinstance(secret, str) else secret["source"]
            target = "/run/secrets/" + source if isinstance(secret, str) else secret.get("target", "/run/secrets/" + source)
            if not target.startswith("/"):
                target = "/run/secrets/" + target
            definition = top_secrets.get(source) or {}
            if "file" not in definition:
                raise Unsupported("secrets.%s: only file secrets are applied" % source)
            emit("arg", "--mount=type=bind,source=%s,target=%s,ro=true" % (host_path(definition["file"]), target))
        healthcheck = service.get("healthcheck")
        if healthcheck is not None:
            if healthcheck.get("disable"):
                emit("arg", "--no-healthcheck")
            else:
                test = healthcheck.get("test")
                if test is not None:
                    emit("arg", "--health-cmd=" + (json.dumps(test[1:]) if isinstance(test, list) else test))
                for key, option in (("interval", "interval"), ("timeout", "timeout"),
                                    ("start_period", "start-period")):
                    if key in healthcheck:
                        emit("arg", "--health-%s=%ss" % (option, seconds(healthcheck[key])))
                if "retries" in healthcheck:
                    emit("arg", "--health-retries=%d" % healthcheck["retries"])
        if service.get("read_only"):
            # Docker's read_only adds no tmpfs mounts; podman's does unless told.
            emit("arg", "--read-only")
            emit("arg", "--read-only-tmpfs=false")
            emit("read_only", "true")
        tmpfs = service.get("tmpfs") or []
        for target in [tmpfs] if isinstance(tmpfs, str) else tmpfs:
            emit("arg", "--tmpfs=" + target)
            emit("tmpfs", target.split(":", 1)[0])
        for cap in service.get("cap_drop") or []:
            emit("arg", "--cap-drop=" + cap)
            if cap.upper() == "ALL" and not service.get("cap_add"):
                emit("cap_drop_all", "true")
        for cap in service.get("cap_add") or []:
            emit("arg", "--cap-add=" + cap)
        for option in service.get("security_opt") or []:
            emit("arg", "--security-opt=" + option)
            if option in ("no-new-privileges", "no-new-privileges:true", "no-new-privileges=true"):
                emit("no_new_privileges", "true")
        if "user" in service:
            emit("arg", "--user=%s" % service["user"])
            emit("user", service["user"])
        for port in service.get("ports") or []:
            if not isinstance(port, str):
                raise Unsupported("%s.ports: only the short syntax is applied: %r" % (where, port))
            parts = port.split(":")
            if len(parts) == 3:
                host, published, container = parts
            elif len(parts) == 2:
                host, (published, container) = "", parts
            else:
                raise Unsupported("%s.ports: %r" % (where, port))
            if host in ("", "0.0.0.0", "::"):
                host = "127.0.0.1"
            if network == "host":
                emit("arg", "--network=host")
                emit("arg", "--env=DSOND_LISTEN=127.0.0.1:%s" % published)
            else:
                emit("arg", "--publish=" + port)
            emit("url", "http://%s:%s" % (host, published))
        if "stop_grace_period" in service:
            grace = seconds(service["stop_grace_period"])
            emit("arg", "--stop-timeout=%d" % grace)
            emit("stop_timeout", grace)
        if "restart" in service:
            emit("note", "%s: restart: %s is not applied (a restart would hide a crash from the check)" % (
                name, service["restart"]))
        if name in oneshots:
            emit("oneshot", "true")
    if len(images) > 1:
        raise Unsupported("services use more than one image: %s" % ", ".join(sorted(images)))
    print("\n".join(out))
    return 0


def slow_upload(port, path, token_file, body_file, marker):
    """PUTs body_file in 16 KiB pieces 0.1 s apart, touches marker after the first; prints the status."""
    body = open(body_file, "rb").read()
    token = open(token_file, encoding="ascii").read().strip()
    connection = socket.create_connection(("127.0.0.1", int(port)), timeout=60)
    head = ("PUT %s HTTP/1.1\r\nHost: 127.0.0.1:%s\r\nAuthorization: Bearer %s\r\n"
            "Content-Type: application/json\r\nContent-Length: %d\r\nConnection: close\r\n\r\n"
            % (path, port, token, len(body)))
    connection.sendall(head.encode("ascii"))
    piece = 16384
    for offset in range(0, len(body), piece):
        connection.sendall(body[offset:offset + piece])
        if offset == 0:
            open(marker, "w").close()
        time.sleep(0.1)
    answer = b""
    while b"\r\n" not in answer:
        data = connection.recv(4096)
        if not data:
            break
        answer += data
    words = answer.split(b"\r\n", 1)[0].split()
    print(words[1].decode() if len(words) > 1 else "no answer: %r" % answer[:200])
    return 0


def main(argv):
    command = argv[1]
    try:
        if command == "mirror":
            return mirror(argv[2])
        if command == "json-get":
            return json_get(argv[2])
        if command == "files":
            return files()
        if command == "compose":
            return translate(*argv[2:7])
        if command == "slow-upload":
            return slow_upload(*argv[2:7])
    except Unsupported as problem:
        print("%s: %s" % (argv[2], problem), file=sys.stderr)
        return 1
    print("unknown command %s" % command, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
__HELPER_PY__

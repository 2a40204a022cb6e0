# syntax=docker/dockerfile:1
#
# dsond container image: build on Debian 12 with the -dev packages, run on
# debian:12-slim with only the runtime libraries, as an unprivileged user.
#
#   docker build -f deploy/Dockerfile -t dsond:0.1.0 \
#       --build-arg DSOND_COMMIT="$(git rev-parse --short HEAD)" .
#   docker compose -f deploy/compose.yaml up
#
# The build stage runs `make` and `make install PREFIX=/usr/local
# DESTDIR=/out`, the same commands as a host install (tests/deploy_check.sh
# checks that). The cache is a volume at /var/lib/dsond; content roots are
# mounted read-only at /content. Listening on 0.0.0.0 needs a bearer token:
# mount it at /run/secrets/dsond_token (compose and Kubernetes secrets), or
# set DSOND_TOKEN_FILE elsewhere, or DSOND_ALLOW_ANONYMOUS_WRITES=true on a
# network you trust.

FROM debian:12-slim AS build
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      build-essential pkg-config libmicrohttpd-dev libjansson-dev libsqlite3-dev zlib1g-dev \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
# .git is not in the build context (Dockerfile.dockerignore): the commit comes in as an argument.
ARG DSOND_COMMIT=unknown
RUN make -j"$(nproc)" COMMIT="$DSOND_COMMIT" \
 && make install PREFIX=/usr/local DESTDIR=/out COMMIT="$DSOND_COMMIT" \
 && /out/usr/local/bin/dsond --version

FROM debian:12-slim
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      libmicrohttpd12 libjansson4 libsqlite3-0 zlib1g \
 && rm -rf /var/lib/apt/lists/* \
 && groupadd --system --gid 10001 dsond \
 && useradd --system --uid 10001 --gid 10001 --home-dir /var/lib/dsond --no-create-home \
      --shell /usr/sbin/nologin dsond \
 && install -d -o 10001 -g 10001 -m 0750 /var/lib/dsond \
 && install -d -m 0755 /content
COPY --from=build /out/usr/local/bin/dsond /usr/local/bin/dsond
COPY --from=build /out/usr/local/share/doc/dsond/ /usr/local/share/doc/dsond/
# The drain (delay + seconds) ends before a plain `docker stop` or `podman
# stop` kills the process (10 s), leaving time to close the cache.
ENV DSOND_LISTEN=0.0.0.0:8080 \
    DSOND_DB=/var/lib/dsond/dsond.sqlite \
    DSOND_CONTENT_ROOTS=/content \
    DSOND_TOKEN_FILE=/run/secrets/dsond_token \
    DSOND_DRAIN_DELAY=0 \
    DSOND_DRAIN_SECONDS=8
VOLUME ["/var/lib/dsond"]
EXPOSE 8080
WORKDIR /var/lib/dsond
USER 10001:10001
STOPSIGNAL SIGTERM
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 \
  CMD ["/usr/local/bin/dsond", "healthcheck"]
ENTRYPOINT ["/usr/local/bin/dsond"]
CMD ["serve"]

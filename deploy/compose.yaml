# docker compose -f deploy/compose.yaml up --build
#
# Before the first start:
#   umask 077; head -c 32 /dev/urandom | od -An -tx1 | tr -d ' \n' > deploy/dsond_token
#   sudo chown 10001 deploy/dsond_token   (the container user must read it)
# and point DSOND_CONTENT_DIR at a DAZ content directory (the folder that
# holds data/, People/, Runtime/...; default deploy/content, created empty).
# `warm` scans the content into the cache volume before `dsond` starts;
# uploads (PUT /v1/files/...) need "Authorization: Bearer $(cat deploy/dsond_token)".
name: dsond

services:
  warm:
    image: dsond:0.1.0
    build:
      context: ..
      dockerfile: deploy/Dockerfile
    entrypoint: ["/bin/sh", "-c", "/usr/local/bin/dsond ingest --root /content --db /var/lib/dsond/dsond.sqlite || [ $$? -eq 1 ]"]
    volumes: &volumes
      - type: bind
        source: ${DSOND_CONTENT_DIR:-./content}
        target: /content
        read_only: true
        bind:
          create_host_path: true
      - type: volume
        source: dsond-cache
        target: /var/lib/dsond
    healthcheck:
      disable: true
    read_only: true
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]

  dsond:
    image: dsond:0.1.0
    depends_on:
      warm:
        condition: service_completed_successfully
    command: ["serve"]
    environment:
      DSOND_LISTEN: 0.0.0.0:8080
      DSOND_TOKEN_FILE: /run/secrets/dsond_token
    ports:
      - "127.0.0.1:${DSOND_PORT:-8080}:8080"
    volumes: *volumes
    secrets:
      - dsond_token
    read_only: true
    tmpfs:
      - /tmp
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    restart: unless-stopped
    stop_grace_period: 30s

volumes:
  dsond-cache: {}

secrets:
  dsond_token:
    file: ${DSOND_TOKEN_PATH:-./dsond_token}

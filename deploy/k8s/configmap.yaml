# Settings of every dsond pod, the writer's (writer.yaml) and the read
# replicas' (deployment.yaml), which take it with envFrom; what only one of
# them uses is in its own `env`. Every variable is listed by `dsond --help`.
apiVersion: v1
kind: ConfigMap
metadata:
  name: dsond
  labels:
    app.kubernetes.io/name: dsond
data:
  DSOND_LISTEN: "0.0.0.0:8080"
  DSOND_DB: /var/lib/dsond/dsond.sqlite
  # Threads are one per CPU the node has unless set: match the CPU limit.
  DSOND_THREADS: "4"
  DSOND_MAX_CONNECTIONS: "1024"
  # Keep the inflated bound well below the memory limit.
  DSOND_MAX_BODY_BYTES: 64M
  DSOND_MAX_INFLATED_BYTES: 256M
  # The parsed tree takes 7-13x the text; 512M still fits a 44 MB figure.
  DSOND_MAX_PARSE_BYTES: 512M
  # Freed memory each malloc arena keeps for the next query (up to 8 arenas
  # a CPU): with 4 threads and the rig cache's 256M, 32M rather than the
  # default 64M keeps a busy pod well inside its 1Gi limit.
  DSOND_HEAP_KEEP_BYTES: 32M
  DSOND_REQUEST_TIMEOUT: "30"
  # Slow clients: headers within 10 s, bodies at 8 KiB/s at least. No
  # per-address cap: through an ingress every client is the ingress.
  DSOND_HEADER_TIMEOUT: "10"
  DSOND_MIN_BODY_RATE: 8K
  DSOND_MAX_CONNECTIONS_PER_IP: "0"
  # preStop sleeps 5 s while the endpoints drop the pod; then in-flight
  # requests get DSOND_DRAIN_SECONDS. terminationGracePeriodSeconds covers both.
  DSOND_DRAIN_DELAY: "0"
  DSOND_DRAIN_SECONDS: "20"
  # Replicas long-poll the writer's change feed; a snapshot is fetched at
  # most every DSOND_FOLLOW_INTERVAL seconds however often the writer changes.
  DSOND_MAX_CHANGES_WAIT: "30"
  DSOND_MAX_CHANGE_WAITERS: "256"
  DSOND_FOLLOW_INTERVAL: "5"
  # Each snapshot being made is a temporary copy of the cache beside it.
  DSOND_MAX_SNAPSHOTS: "2"
  DSOND_MAX_SNAPSHOT_BYTES: 16G
  # Browsers: no --cors-origin, and Host unchecked on 0.0.0.0 (Service and
  # ingress names are not dsond's to know; writes need the token anyway).
  # DSOND_ALLOWED_HOSTS: "dsond,.svc.cluster.local" checks Host (pod IPs pass).

# Settings of every dsond replica (envFrom in deployment.yaml). Every
# variable is listed by `dsond --help`.
apiVersion: v1
kind: ConfigMap
metadata:
  name: dsond
  labels:
    app.kubernetes.io/name: dsond
data:
  DSOND_LISTEN: "0.0.0.0:8080"
  DSOND_DB: /var/lib/dsond/dsond.sqlite
  DSOND_CONTENT_ROOTS: /content
  DSOND_TOKEN_FILE: /run/secrets/dsond/token
  # Threads are one per CPU the node has unless set: match the CPU limit.
  DSOND_THREADS: "4"
  DSOND_MAX_CONNECTIONS: "1024"
  # Keep the inflated bound well below the memory limit.
  DSOND_MAX_BODY_BYTES: 64M
  DSOND_MAX_INFLATED_BYTES: 256M
  # The parsed tree takes 7-13x the text; 512M still fits a 44 MB figure.
  DSOND_MAX_PARSE_BYTES: 512M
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
  # Browsers: no --cors-origin, and Host unchecked on 0.0.0.0 (Service and
  # ingress names are not dsond's to know; writes need the token anyway).
  # DSOND_ALLOWED_HOSTS: "dsond,.svc.cluster.local" checks Host (pod IPs pass).

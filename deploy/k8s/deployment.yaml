# The read replicas. Each starts from the writer's snapshot (the init
# container's `dsond snapshot`, retried by the kubelet until the writer
# answers) and then follows the writer's change feed (DSOND_FOLLOW): when
# the writer has changed, the replica fetches a new snapshot and swaps it
# in, whole. It serves its copy read-only (--read-only is implied): writes
# are 405 read-only, there is nothing to scan and no content volume to
# mount, and no token is needed, since nothing can be written. Replicas
# share nothing with each other, so any number of them can run behind the
# `dsond` Service; the autoscaler owns the count. See the README, "Read
# replicas".
#
# Needs: the image (deploy/Dockerfile) and the writer (writer.yaml, with
# the dsond-content claim and the dsond-token secret:
#   kubectl create secret generic dsond-token --from-file=token=./dsond_token).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: dsond
  labels:
    app.kubernetes.io/name: dsond
    app.kubernetes.io/component: replica
spec:
  # No `replicas`: the HorizontalPodAutoscaler (hpa.yaml) owns the count.
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app.kubernetes.io/name: dsond
      app.kubernetes.io/component: replica
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: dsond
        app.kubernetes.io/component: replica
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8080"
        prometheus.io/path: /metrics
    spec:
      automountServiceAccountToken: false
      enableServiceLinks: false
      # preStop 5 s + DSOND_DRAIN_DELAY 0 s + DSOND_DRAIN_SECONDS 20 s + margin.
      terminationGracePeriodSeconds: 40
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        fsGroupChangePolicy: OnRootMismatch
        seccompProfile:
          type: RuntimeDefault
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: dsond
              app.kubernetes.io/component: replica
      initContainers:
        # The writer's GET /v1/snapshot into the cache file, checked and
        # renamed into place; a failure (the writer not up yet) exits 1 and
        # the kubelet runs it again.
        - name: fetch-snapshot
          image: dsond:0.1.0
          imagePullPolicy: IfNotPresent
          command: ["/usr/local/bin/dsond", "snapshot", "--db", "/var/lib/dsond/dsond.sqlite"]
          envFrom:
            - configMapRef:
                name: dsond
          env:
            - name: DSOND_FOLLOW
              value: http://dsond-writer
          resources:
            requests:
              cpu: 100m
              memory: 64Mi
            limits:
              cpu: "1"
              memory: 256Mi
          securityContext:
            runAsNonRoot: true
            runAsUser: 10001
            runAsGroup: 10001
            readOnlyRootFilesystem: true
            allowPrivilegeEscalation: false
            privileged: false
            capabilities:
              drop: ["ALL"]
            seccompProfile:
              type: RuntimeDefault
          volumeMounts:
            - name: cache
              mountPath: /var/lib/dsond
            - name: tmp
              mountPath: /tmp
      containers:
        - name: dsond
          image: dsond:0.1.0
          imagePullPolicy: IfNotPresent
          args: ["serve"]
          ports:
            - name: http
              containerPort: 8080
              protocol: TCP
          envFrom:
            - configMapRef:
                name: dsond
          env:
            # Follow the writer (implies --read-only).
            - name: DSOND_FOLLOW
              value: http://dsond-writer
          startupProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 2
            timeoutSeconds: 2
            failureThreshold: 30
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 10
            timeoutSeconds: 2
            failureThreshold: 3
          lifecycle:
            preStop:
              exec:
                command: ["/bin/sleep", "5"]
          resources:
            requests:
              cpu: 500m
              memory: 256Mi
            limits:
              cpu: "4"
              memory: 1Gi
          securityContext:
            runAsNonRoot: true
            runAsUser: 10001
            runAsGroup: 10001
            readOnlyRootFilesystem: true
            allowPrivilegeEscalation: false
            privileged: false
            capabilities:
              drop: ["ALL"]
            seccompProfile:
              type: RuntimeDefault
          volumeMounts:
            - name: cache
              mountPath: /var/lib/dsond
            - name: tmp
              mountPath: /tmp
      volumes:
        # The cache and, while a new snapshot downloads, the next one:
        # two caches' worth.
        - name: cache
          emptyDir:
            sizeLimit: 8Gi
        - name: tmp
          emptyDir:
            medium: Memory
            sizeLimit: 64Mi

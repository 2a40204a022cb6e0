# The writer: the one dsond that builds and changes the cache. Its init
# container builds the cache offline from the read-only content volume
# (`dsond ingest --root`), then it serves writes (uploads, bundles, scans;
# the token is needed) and the two routes the read replicas live on:
# GET /v1/snapshot, which they start from, and GET /v1/changes, which they
# follow. One replica, recreated rather than rolled: two writers would be
# two caches (two cache_ids), and the replicas would flap between them.
#
# Its cache is an emptyDir: recreating the pod rebuilds it from the content
# volume, under a new cache_id, and every replica then starts over from a
# new snapshot. Uploads to it last as long as the pod; to keep them across
# restarts, make the `cache` volume a PersistentVolumeClaim
# (ReadWriteOnce) instead.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: dsond-writer
  labels:
    app.kubernetes.io/name: dsond
    app.kubernetes.io/component: writer
spec:
  replicas: 1
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app.kubernetes.io/name: dsond
      app.kubernetes.io/component: writer
  strategy:
    type: Recreate
  template:
    metadata:
      labels:
        app.kubernetes.io/name: dsond
        app.kubernetes.io/component: writer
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
      initContainers:
        # Exit status 1 means some files failed to ingest (listed in the
        # report on stdout): the pod still starts; anything else stops it.
        - name: build-cache
          image: dsond:0.1.0
          imagePullPolicy: IfNotPresent
          command:
            - /bin/sh
            - -c
            - /usr/local/bin/dsond ingest --root /content --db /var/lib/dsond/dsond.sqlite || [ $? -eq 1 ]
          envFrom:
            - configMapRef:
                name: dsond
          resources:
            requests:
              cpu: 250m
              memory: 256Mi
            limits:
              cpu: "2"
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
            - name: content
              mountPath: /content
              readOnly: true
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
            # Scans and on-demand loads read the content volume.
            - name: DSOND_CONTENT_ROOTS
              value: /content
            - name: DSOND_TOKEN_FILE
              value: /run/secrets/dsond/token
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
            - name: content
              mountPath: /content
              readOnly: true
            - name: tmp
              mountPath: /tmp
            - name: token
              mountPath: /run/secrets/dsond
              readOnly: true
      volumes:
        # The cache, and up to DSOND_MAX_SNAPSHOTS copies of it while
        # snapshots are made for replicas: three caches' worth.
        - name: cache
          emptyDir:
            sizeLimit: 12Gi
        - name: tmp
          emptyDir:
            medium: Memory
            sizeLimit: 64Mi
        - name: content
          persistentVolumeClaim:
            claimName: dsond-content
            readOnly: true
        - name: token
          secret:
            secretName: dsond-token
            defaultMode: 0440

# dsond replicas. Each pod warms its own SQLite cache (an emptyDir) from the
# shared read-only content volume in an init container, then serves; no
# state is shared between pods, so any number of them can run. Uploads and
# scans through the API change only the pod that receives them: keep the
# content volume the source of truth (see the README, Deployment).
#
# Needs: the image (deploy/Dockerfile), a ReadOnlyMany claim `dsond-content`
# holding a DAZ content directory, and the token secret:
#   kubectl create secret generic dsond-token --from-file=token=./dsond_token
apiVersion: apps/v1
kind: Deployment
metadata:
  name: dsond
  labels:
    app.kubernetes.io/name: dsond
spec:
  # No `replicas`: the HorizontalPodAutoscaler (hpa.yaml) owns the count.
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app.kubernetes.io/name: dsond
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: dsond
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
      initContainers:
        # Exit status 1 means some files failed to ingest (listed in the
        # report on stdout): the pod still starts; anything else stops it.
        - name: warm-cache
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
        - name: cache
          emptyDir:
            sizeLimit: 4Gi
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

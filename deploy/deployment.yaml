# smoothpath: stateless, so it scales by replicas (hpa.yaml), one uvicorn worker per pod.
# Build and push the image first (docker build -t <registry>/smoothpath:0.1.0 .) and set
# the image below, or with kustomize: kustomize edit set image smoothpath=<registry>/smoothpath:0.1.0
apiVersion: apps/v1
kind: Deployment
metadata:
  name: smoothpath
  labels:
    app.kubernetes.io/name: smoothpath
spec:
  replicas: 2
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app.kubernetes.io/name: smoothpath
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 0
      maxSurge: 1
  template:
    metadata:
      labels:
        app.kubernetes.io/name: smoothpath
    spec:
      # longer than uvicorn's graceful shutdown (30 s) plus the preStop pause
      terminationGracePeriodSeconds: 45
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: smoothpath
          image: smoothpath:0.1.0
          imagePullPolicy: IfNotPresent
          # no command/args: the image's CMD, smoothpath serve
          ports:
            - name: http
              containerPort: 8000
              protocol: TCP
          env:
            - name: SMOOTHPATH_HOST
              value: "0.0.0.0"
            - name: SMOOTHPATH_PORT
              value: "8000"
            - name: SMOOTHPATH_WORKERS
              value: "1"
            - name: SMOOTHPATH_LOG_LEVEL
              value: info
            # Optional API keys (every route but /health and /ready then needs one):
            # - name: SMOOTHPATH_API_KEYS
            #   valueFrom:
            #     secretKeyRef: {name: smoothpath-api-keys, key: keys}
          resources:
            requests:
              cpu: "1"
              memory: 512Mi
            limits:
              memory: 1Gi
          # the pose-table cache is warmed at start-up: the server listens (and /ready is 200) once it is warm
          startupProbe:
            httpGet:
              path: /ready
              port: http
            periodSeconds: 2
            failureThreshold: 60
          readinessProbe:
            httpGet:
              path: /ready
              port: http
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 2
          livenessProbe:
            httpGet:
              path: /health
              port: http
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          lifecycle:
            preStop:
              # let the endpoints drop this pod before uvicorn stops accepting
              exec:
                command: ["python", "-c", "import time; time.sleep(5)"]
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: tmp
              mountPath: /tmp
      volumes:
        # writable scratch (and PROMETHEUS_MULTIPROC_DIR if SMOOTHPATH_WORKERS > 1)
        - name: tmp
          emptyDir:
            sizeLimit: 64Mi

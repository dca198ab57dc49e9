# trajopt-server replicas. Replicas share nothing at run time: each holds the
# robots from the models volume plus whatever clients registered on it, and
# clients re-register on NOT_FOUND (deploy/README.md).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: trajopt-server
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: trajopt-server
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: trajopt-server
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
        prometheus.io/path: /metrics
    spec:
      # Longer than the preStop sleep (5 s) plus TRAJOPT_DRAIN_GRACE_S (20 s):
      # running plans finish or are cancelled before the kubelet's SIGKILL.
      terminationGracePeriodSeconds: 40
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: trajopt-server
          image: trajopt-service:latest
          imagePullPolicy: IfNotPresent
          args:
            - --listen=0.0.0.0:50051
            - --metrics-listen=0.0.0.0:9464
            - --model-dir=/opt/trajopt/share/trajopt/models
            - --model-dir=/models
          envFrom:
            - configMapRef:
                name: trajopt-server-flags
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
            - name: metrics
              containerPort: 9464
              protocol: TCP
          # The standard grpc.health.v1 service (gRPC probes: Kubernetes >= 1.24).
          # Older clusters: exec ["trajopt", "--server", "127.0.0.1:50051",
          # "--timeout-s", "3", "health"] instead.
          startupProbe:
            grpc:
              port: 50051
            periodSeconds: 2
            failureThreshold: 30
          readinessProbe:
            grpc:
              port: 50051
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 50051
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          lifecycle:
            # Let endpoint removal reach clients and DNS before SIGTERM
            # starts the drain.
            preStop:
              exec:
                command: ["sleep", "5"]
          resources:
            requests:
              cpu: "2"
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 2Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          volumeMounts:
            - name: models
              mountPath: /models
              readOnly: true
      volumes:
        - name: models
          persistentVolumeClaim:
            claimName: trajopt-models
            readOnly: true

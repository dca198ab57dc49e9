# trajopt-server replicas. Replicas share nothing at run time: each holds the
# robots from the models volume plus whatever clients registered on it, and
# clients re-register on NOT_FOUND (deploy/README.md).
#
# gRPC is TLS with a bearer token per tenant, both from Secrets that
# deploy/make-secrets.sh prints the commands for: trajopt-server-tls
# (tls.crt, tls.key, ca.crt) and trajopt-server-tokens (tokens: the hashes).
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
            - --tls-cert=/etc/trajopt/tls/tls.crt
            - --tls-key=/etc/trajopt/tls/tls.key
            - --tokens=/etc/trajopt/tokens/tokens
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
          # The standard grpc.health.v1 service, which needs no token, through
          # the CLI: the kubelet's own gRPC probes cannot talk TLS.
          startupProbe:
            exec:
              command: &health ["/opt/trajopt/bin/trajopt", "--server", "127.0.0.1:50051",
                                "--tls-ca", "/etc/trajopt/tls/ca.crt", "--timeout-s", "3",
                                "health"]
            periodSeconds: 2
            timeoutSeconds: 5
            failureThreshold: 30
          readinessProbe:
            exec:
              command: *health
            periodSeconds: 5
            timeoutSeconds: 5
            failureThreshold: 2
          livenessProbe:
            exec:
              command: *health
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
            - name: tls
              mountPath: /etc/trajopt/tls
              readOnly: true
            - name: tokens
              mountPath: /etc/trajopt/tokens
              readOnly: true
      volumes:
        - name: models
          persistentVolumeClaim:
            claimName: trajopt-models
            readOnly: true
        # Readable by the server's group (fsGroup 10001) only.
        - name: tls
          secret:
            secretName: trajopt-server-tls
            defaultMode: 0440
        - name: tokens
          secret:
            secretName: trajopt-server-tokens
            defaultMode: 0440

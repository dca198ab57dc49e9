# trajopt-server with Prometheus and Grafana on one machine.
#
#   deploy/make-secrets.sh          # once: CA, server certificate, tokens in deploy/secrets
#   docker compose -f deploy/compose/compose.yaml up --build
#
#   gRPC        localhost:50051, TLS, a bearer token per tenant:
#               TRAJOPT_TOKEN=$(cat deploy/secrets/token.demo) \
#                 trajopt --server localhost:50051 --tls-ca deploy/secrets/ca.crt health
#   /metrics    http://localhost:9464/metrics (plain HTTP, this host only)
#   Prometheus  http://localhost:9090
#   Grafana     http://localhost:3000 (anonymous viewer; dashboard "trajopt-service")
name: trajopt

services:
  trajopt-server:
    build:
      context: ../..
      dockerfile: Dockerfile
    image: trajopt-service:latest
    command:
      - --listen=0.0.0.0:50051
      - --metrics-listen=0.0.0.0:9464
      - --workers=2
      - --queue-depth=64
      - --drain-grace-s=20
      - --log-format=json
      - --model-dir=/opt/trajopt/share/trajopt/models
      - --model-dir=/models
      - --tls-cert=/run/secrets/tls_cert
      - --tls-key=/run/secrets/tls_key
      - --tokens=/run/secrets/tokens
      - --tenant-max-plans=32
    environment:
      # The image's HEALTHCHECK (trajopt health, which needs no token) talks
      # TLS to 127.0.0.1, which the certificate names.
      TRAJOPT_TLS_CA: /run/secrets/tls_ca
    secrets: [tls_cert, tls_key, tls_ca, tokens]
    ports:
      - "50051:50051"
      # Plain HTTP without authentication: published on this host only;
      # Prometheus reaches it over the compose network.
      - "127.0.0.1:9464:9464"
    volumes:
      # Extra robots: every *.urdf (with its .srdf beside it) in ./models or
      # one folder below is registered at start.
      - ./models:/models:ro
    # Longer than --drain-grace-s, so that running plans finish on `down`.
    stop_grace_period: 30s
    # The image's HEALTHCHECK (trajopt health) marks the container healthy.
    restart: unless-stopped

  prometheus:
    image: prom/prometheus:v2.53.0
    command:
      - --config.file=/etc/prometheus/prometheus.yml
      - --storage.tsdb.retention.time=7d
    ports:
      - "9090:9090"
    volumes:
      - ./prometheus.yml:/etc/prometheus/prometheus.yml:ro
    depends_on:
      - trajopt-server

  grafana:
    image: grafana/grafana:11.1.0
    environment:
      GF_AUTH_ANONYMOUS_ENABLED: "true"
      GF_AUTH_ANONYMOUS_ORG_ROLE: Viewer
      GF_DASHBOARDS_DEFAULT_HOME_DASHBOARD_PATH: /var/lib/grafana/dashboards/trajopt.json
    ports:
      - "3000:3000"
    volumes:
      - ./grafana/provisioning:/etc/grafana/provisioning:ro
      - ./grafana/dashboards:/var/lib/grafana/dashboards:ro
    depends_on:
      - prometheus

# From deploy/make-secrets.sh. Compose bind-mounts them as they are, so the
# key and the tokens file must be readable by uid 10001, the server's user
# (e.g. `sudo chown 10001 deploy/secrets/server.key deploy/secrets/tokens`).
secrets:
  tls_cert:
    file: ../secrets/server.crt
  tls_key:
    file: ../secrets/server.key
  tls_ca:
    file: ../secrets/ca.crt
  tokens:
    file: ../secrets/tokens

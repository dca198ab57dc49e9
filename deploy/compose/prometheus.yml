# Prometheus for the compose stack: scrapes trajopt-server's /metrics.
global:
  scrape_interval: 5s
  evaluation_interval: 5s

scrape_configs:
  - job_name: trajopt-server
    metrics_path: /metrics
    static_configs:
      - targets: ["trajopt-server:9464"]

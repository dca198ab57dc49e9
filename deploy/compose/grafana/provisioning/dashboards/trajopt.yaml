# Loads every dashboard JSON in /var/lib/grafana/dashboards.
apiVersion: 1
providers:
  - name: trajopt
    folder: ""
    type: file
    disableDeletion: true
    allowUiUpdates: false
    options:
      path: /var/lib/grafana/dashboards

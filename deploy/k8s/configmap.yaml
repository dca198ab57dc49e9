# trajopt-server's tunable flags, as the environment variables the server
# reads (each flag has one: --workers <-> TRAJOPT_WORKERS; see
# `trajopt-server --help`). A flag on the command line would win; the
# Deployment passes only the addresses and model folders as flags.
apiVersion: v1
kind: ConfigMap
metadata:
  name: trajopt-server-flags
data:
  # Match resources.limits.cpu in the Deployment: one planning thread per core.
  TRAJOPT_WORKERS: "2"
  TRAJOPT_QUEUE_DEPTH: "32"
  TRAJOPT_MAX_MESSAGE_BYTES: "67108864"
  # Must stay below terminationGracePeriodSeconds minus the preStop sleep.
  TRAJOPT_DRAIN_GRACE_S: "20"
  # One tenant may hold at most half of the workers plus queue.
  TRAJOPT_TENANT_MAX_PLANS: "17"
  TRAJOPT_LOG_LEVEL: info
  TRAJOPT_LOG_FORMAT: json

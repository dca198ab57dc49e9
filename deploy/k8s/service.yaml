# Headless: DNS returns one A record per ready pod, so a gRPC client with
# the round_robin policy and target dns:///trajopt-server.NAMESPACE.svc:50051
# connects to every replica and spreads *calls* over them. gRPC connections
# are long-lived (one HTTP/2 connection carries every call of a client); a
# plain ClusterIP Service balances per connection (kube-proxy picks a pod when
# the TCP connection opens), not per request, so one client would keep every
# call on one pod.
# Clients that cannot balance themselves go through an L7 gRPC proxy (nginx
# grpc_pass, Envoy, a service mesh) pointed at this Service.
apiVersion: v1
kind: Service
metadata:
  name: trajopt-server
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: trajopt-server
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: grpc
    - name: metrics
      port: 9464
      targetPort: metrics
      protocol: TCP

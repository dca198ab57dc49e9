#!/usr/bin/env bash
# Makes what a TLS deployment with tenants needs, with the openssl command:
# a private CA, a server certificate it signed, a client certificate (for
# --tls-client-ca), one random bearer token per tenant and the --tokens file
# of their hashes.
#
#   deploy/make-secrets.sh [OUTDIR [TENANT ...]]     (default: deploy/secrets demo)
#
# The server certificate names localhost, 127.0.0.1 (the health probes),
# trajopt-server (compose) and trajopt-server.$NAMESPACE.svc[.cluster.local]
# (Kubernetes; NAMESPACE defaults to "default"), plus any DNS names in
# $EXTRA_SANS (comma-separated). Files already there are kept: delete the
# folder to start over. Keys and tokens are readable by their owner only;
# compose bind-mounts them into a container running as uid 10001 (see
# deploy/README.md).
set -euo pipefail
cd "$(dirname "$0")/.."

out=${1:-deploy/secrets}
shift || true
tenants=("$@")
[ ${#tenants[@]} -gt 0 ] || tenants=(demo)
namespace=${NAMESPACE:-default}

mkdir -p "$out"
umask 077
cd "$out"

sans="DNS:localhost,IP:127.0.0.1,DNS:trajopt-server"
sans+=",DNS:trajopt-server.$namespace.svc,DNS:trajopt-server.$namespace.svc.cluster.local"
extra=${EXTRA_SANS:-}
for name in ${extra//,/ }; do sans+=",DNS:$name"; done

new_key="-newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes"
if [ ! -e ca.key ]; then
  # shellcheck disable=SC2086
  openssl req -x509 $new_key -keyout ca.key -out ca.crt -days 3650 -subj /CN=trajopt-ca \
    -addext basicConstraints=critical,CA:TRUE -addext keyUsage=critical,keyCertSign,cRLSign \
    2>/dev/null
fi
sign() {  # name, subject, extensions
  [ -e "$1.key" ] && return
  # shellcheck disable=SC2086
  openssl req -new $new_key -keyout "$1.key" -out "$1.csr" -subj "/CN=$2" 2>/dev/null
  openssl x509 -req -in "$1.csr" -CA ca.crt -CAkey ca.key -CAcreateserial -days 825 \
    -extfile <(printf '%s\n' "$3") -out "$1.crt" 2>/dev/null
  rm "$1.csr"
}
sign server trajopt-server "basicConstraints=CA:FALSE
extendedKeyUsage=serverAuth
subjectAltName=$sans"
sign client trajopt-client "basicConstraints=CA:FALSE
extendedKeyUsage=clientAuth"

touch tokens
for tenant in "${tenants[@]}"; do
  [ -e "token.$tenant" ] && continue
  openssl rand -hex 32 | tr -d '\n' > "token.$tenant"
  printf '%s %s\n' "$tenant" "$(sha256sum < "token.$tenant" | cut -d' ' -f1)" >> tokens
done
chmod 644 ca.crt server.crt client.crt

cat <<EOF
Made in $out: ca.crt ca.key server.crt server.key client.crt client.key tokens token.<tenant>
Give each tenant its token.<tenant>; the server needs only tokens (hashes) and the server pair.
Kubernetes (namespace $namespace):
  kubectl create secret generic trajopt-server-tls -n $namespace \\
    --from-file=tls.crt=$out/server.crt --from-file=tls.key=$out/server.key \\
    --from-file=ca.crt=$out/ca.crt
  kubectl create secret generic trajopt-server-tokens -n $namespace --from-file=tokens=$out/tokens
A client:
  TRAJOPT_TOKEN=\$(cat $out/token.${tenants[0]}) trajopt --server HOST:50051 --tls-ca $out/ca.crt health
EOF

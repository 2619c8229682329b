#!/usr/bin/env bash
# Makes a test certificate authority and one certificate per process for the secure bus, in
# ./certs (or $1): router, arena, robot_0 … robot_3, viewer. The common name (CN) of each is what
# the router's access control (router.json5) names. For a real lab, keep ca-key.pem offline.
set -euo pipefail
dir="${1:-certs}"
mkdir -p "$dir"
cd "$dir"
days=30
openssl req -x509 -newkey rsa:2048 -nodes -keyout ca-key.pem -out ca.pem -days "$days" \
  -subj "/CN=swarmcast-lab-ca" 2>/dev/null
for name in router arena robot_0 robot_1 robot_2 robot_3 viewer; do
  openssl req -newkey rsa:2048 -nodes -keyout "$name-key.pem" -out "$name.csr" \
    -subj "/CN=$name" 2>/dev/null
  printf 'subjectAltName=IP:127.0.0.1,DNS:localhost\n' > "$name.ext"
  openssl x509 -req -in "$name.csr" -CA ca.pem -CAkey ca-key.pem -CAcreateserial \
    -out "$name.pem" -days "$days" -extfile "$name.ext" 2>/dev/null
  rm -f "$name.csr" "$name.ext"
done
echo "certificates in $(pwd)"

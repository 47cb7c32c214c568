#!/bin/sh
# Make a private CA and the coordinator's TLS certificate for Zenoh (openssl only).
#   deploy/make-certs.sh OUT_DIR COORDINATOR_HOST [COORDINATOR_IP]
# writes OUT_DIR/ca.pem, ca.key (keep it offline), coordinator.key, coordinator.pem.
# COORDINATOR_HOST (and COORDINATOR_IP) go into the certificate's subjectAltName: the
# name or address the workers put in --connect tls/HOST:7447 must be one of them.
set -eu
out=${1:?usage: make-certs.sh OUT_DIR COORDINATOR_HOST [COORDINATOR_IP]}
host=${2:?usage: make-certs.sh OUT_DIR COORDINATOR_HOST [COORDINATOR_IP]}
ip=${3:-}
days=${DAYS:-825}
san="DNS:$host"
[ -n "$ip" ] && san="$san,IP:$ip"
mkdir -p "$out"
umask 077
openssl req -x509 -newkey rsa:3072 -nodes -sha256 -days "$days" \
  -keyout "$out/ca.key" -out "$out/ca.pem" -subj "/CN=locoman cluster CA" 2>/dev/null
openssl req -newkey rsa:3072 -nodes -sha256 \
  -keyout "$out/coordinator.key" -out "$out/coordinator.csr" -subj "/CN=$host" 2>/dev/null
printf 'subjectAltName=%s\nbasicConstraints=CA:FALSE\nextendedKeyUsage=serverAuth\n' "$san" \
  > "$out/coordinator.ext"
openssl x509 -req -sha256 -days "$days" -in "$out/coordinator.csr" -CA "$out/ca.pem" \
  -CAkey "$out/ca.key" -CAcreateserial -out "$out/coordinator.pem" \
  -extfile "$out/coordinator.ext" 2>/dev/null
rm -f "$out/coordinator.csr" "$out/coordinator.ext" "$out/ca.srl"
chmod 644 "$out/ca.pem" "$out/coordinator.pem"
echo "wrote $out/ca.pem $out/ca.key $out/coordinator.key $out/coordinator.pem ($san)"

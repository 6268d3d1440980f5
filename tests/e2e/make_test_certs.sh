#!/usr/bin/env bash
# Test certificates for the TLS tests (tests/e2e/security_test.cpp), made at build time with openssl:
#   ca.pem / ca.key          the test CA
#   server.pem / server.key  signed by it, for localhost and 127.0.0.1
#   client.pem / client.key  signed by it (mutual TLS)
#   other-ca.pem, stranger.pem / stranger.key   another CA and a client certificate it signed
# Usage: make_test_certs.sh OUTDIR (the files are written there; nothing is secret, all are throwaway).
set -euo pipefail
out="${1:?usage: make_test_certs.sh OUTDIR}"
mkdir -p "$out"
cd "$out"
days=3650
ca() {  # name
  openssl req -x509 -newkey rsa:2048 -nodes -keyout "$1.key" -out "$1.pem" -days $days \
    -subj "/CN=essgraph test $1" -addext "basicConstraints=critical,CA:TRUE" \
    -addext "keyUsage=critical,keyCertSign,cRLSign" 2>/dev/null
}
leaf() {  # name ca extensions
  openssl req -newkey rsa:2048 -nodes -keyout "$1.key" -out "$1.csr" -subj "/CN=essgraph test $1" 2>/dev/null
  printf '%s\n' "$3" > "$1.ext"
  openssl x509 -req -in "$1.csr" -CA "$2.pem" -CAkey "$2.key" -CAcreateserial -out "$1.pem" -days $days \
    -extfile "$1.ext" 2>/dev/null
  rm -f "$1.csr" "$1.ext"
}
ca ca
ca other-ca
leaf server ca "subjectAltName=DNS:localhost,IP:127.0.0.1
extendedKeyUsage=serverAuth"
leaf client ca "extendedKeyUsage=clientAuth"
leaf stranger other-ca "extendedKeyUsage=clientAuth"
rm -f ./*.srl

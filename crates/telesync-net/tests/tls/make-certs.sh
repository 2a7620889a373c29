#!/bin/sh
# Makes the test-only certificates of tests/tls.rs, with the commands of docs/tls.md:
#   ca.pem                 the run's certificate authority
#   node.pem, node.key     the identity the four nodes share in the test, for 127.0.0.1
#   rogue-ca.pem           another authority, that nobody trusts
#   rogue.pem, rogue.key   an identity it signed, for 127.0.0.1
# They are valid for 100 years, so that the tests do not start failing on a date. The keys are
# published with the repository: they authenticate nothing outside these tests.
set -eu
cd "$(dirname "$0")"
days=36500
make_ca() { # NAME: NAME.pem, NAME.key
  openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days $days \
      -subj "/CN=telesync test $1" -keyout "$1.key" -out "$1.pem"
}
make_identity() { # NAME CA: NAME.pem, NAME.key signed by CA
  openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -subj "/CN=$1" \
      -addext "subjectAltName=IP:127.0.0.1,DNS:localhost" \
      -addext "extendedKeyUsage=serverAuth,clientAuth" -keyout "$1.key" -out "$1.csr"
  openssl x509 -req -in "$1.csr" -CA "$2.pem" -CAkey "$2.key" -CAcreateserial -days $days \
      -copy_extensions copy -out "$1.pem"
  rm "$1.csr"
}
make_ca ca
make_identity node ca
make_ca rogue-ca
make_identity rogue rogue-ca
# The authorities' keys are not needed by the tests.
rm -f ca.key rogue-ca.key ca.srl rogue-ca.srl

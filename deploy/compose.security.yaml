# DDS Security for deploy/compose.yaml: every container mounts a keystore
# read-only and authenticates as its own role's identity (docs/OPERATIONS.md
# "Security"). Make the keystore on a trusted machine and copy only what the
# hosts need (no CA key):
#   build/bin/lamem-keys create var/keys/ca-store
#   build/bin/lamem-keys export var/keys/ca-store deploy/keystore
#   podman-compose -p lamem -f deploy/compose.yaml -f deploy/compose.security.yaml up -d
# LAMEM_KEYSTORE overrides the host path (relative to deploy/).
x-secure: &secure
  environment:
    LAMEM_DDS_SECURITY: /etc/lamem/keystore
  volumes:
    - ${LAMEM_KEYSTORE:-./keystore}:/etc/lamem/keystore:ro

services:
  encoder: *secure
  reasoner: *secure
  action-expert: *secure
  memory:
    environment:
      LAMEM_DDS_SECURITY: /etc/lamem/keystore
    volumes:
      - memory-data:/var/lib/lamem/memory
      - ${LAMEM_KEYSTORE:-./keystore}:/etc/lamem/keystore:ro
  sim:
    environment:
      LAMEM_DDS_SECURITY: /etc/lamem/keystore
    volumes:
      - results:/var/lib/lamem/results
      - ${LAMEM_KEYSTORE:-./keystore}:/etc/lamem/keystore:ro

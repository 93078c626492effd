# Two replicas of the memory service for deploy/compose.yaml (docs/OPERATIONS.md
# "Replicas"): both consume the same inputs and build identical vaults, each
# in its own volume; the reasoner uses the first answer. Either may die, or
# lose its volume, while the other serves; a restarted one catches up from
# the live one over DDS (lamem/memory_sync) before it serves.
#   podman-compose -p lamem -f deploy/compose.yaml -f deploy/compose.replicas.yaml up -d
# With security add -f deploy/compose.security.yaml before this file and give
# memory-r1 the same keystore mount as memory.
x-lamem: &lamem
  image: localhost/lamem:latest
  environment:
    LAMEM_DDS_VENDOR: "${LAMEM_DDS_VENDOR:-cyclone}"
    LAMEM_DDS_DOMAIN: "${LAMEM_DDS_DOMAIN:-0}"
    LAMEM_DDS_NETWORK: any
    LAMEM_CHECKPOINT: /opt/lamem/checkpoints/tiny-tabletop
    LAMEM_LOG_LEVEL: "${LAMEM_LOG_LEVEL:-info}"
    OMP_WAIT_POLICY: passive
  restart: unless-stopped
  stop_grace_period: 10s

services:
  memory:
    command: ["lamem-memory", "--data-dir", "/var/lib/lamem/memory", "--shard", "0/1", "--replica", "0/2"]

  memory-r1:
    <<: *lamem
    command: ["lamem-memory", "--data-dir", "/var/lib/lamem/memory", "--shard", "0/1", "--replica", "1/2"]
    volumes:
      - memory-data-r1:/var/lib/lamem/memory

  sim:
    depends_on: [encoder, memory, memory-r1, reasoner, action-expert]

volumes:
  memory-data-r1:

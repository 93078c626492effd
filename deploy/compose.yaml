# lamem: one container per pipeline stage plus the synthetic robot (lamem-sim).
# Run it with deploy/compose-up.sh (builds the images first), or by hand:
#   podman-compose -p lamem -f deploy/compose.yaml up -d      (or: docker compose ...)
# Standard compose keys only (works with podman-compose 1.0.3 and docker compose).
#
# Networking: every container is on the project's default bridge network and
# DDS discovers peers there by multicast (LAMEM_DDS_NETWORK=any). The default,
# loopback-only discovery would see nothing outside each container. See
# docs/OPERATIONS.md for why this is used rather than network_mode: host.
#
# The checkpoint inside the image is the default, tiny-tabletop: a memory
# policy (docs/RESULTS.md).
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
  encoder:
    <<: *lamem
    command: ["lamem-encoder"]

  memory:
    <<: *lamem
    command: ["lamem-memory", "--data-dir", "/var/lib/lamem/memory", "--shard", "0/1"]
    volumes:
      - memory-data:/var/lib/lamem/memory

  reasoner:
    <<: *lamem
    command: ["lamem-reasoner"]

  action-expert:
    <<: *lamem
    command: ["lamem-action-expert"]

  sim:
    <<: *lamem
    restart: "no"
    depends_on: [encoder, memory, reasoner, action-expert]
    command: ["lamem-sim", "--episodes", "${LAMEM_EPISODES:-2}", "--steps", "${LAMEM_STEPS:-20}",
              "--seed", "${LAMEM_SEED:-1}", "--out", "/var/lib/lamem/results/results.json"]
    volumes:
      - results:/var/lib/lamem/results

volumes:
  memory-data:
  results:

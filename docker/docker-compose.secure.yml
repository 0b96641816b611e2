# The deployment of docker-compose.yml with a bus that lets no one in: TLS with mutual
# authentication on every connection, and the router enforcing the access control of the
# scenario (docs/multihost.md, "Secure deployment"). First, on the Docker host:
#
#   skyground certs init docker/certs --scenario docker/scenarios/pingpong-split.toml --host router
#   chown -R 1000 docker/certs   # unless made by uid 1000: the image's skyground user reads the keys
#   docker compose -p skyground -f docker/docker-compose.secure.yml up --build --exit-code-from coordinator
#   docker cp "$(docker compose -p skyground -f docker/docker-compose.secure.yml ps -q coordinator)":/runs/pingpong ./runs/
#   docker compose -p skyground -f docker/docker-compose.secure.yml down -v   # before the next run
#
# (`docker-compose` for `docker compose` with 1.29.) docker/certs holds the CA, a
# certificate and key per process, and zenohd.json5 (the router's configuration with TLS
# and the generated access control, read by `skyground router` and zenohd alike). It is
# mounted read-only, never copied into the image. The keys (mode 0600) must belong to
# uid 1000, the image's skyground user. SKYGROUND_CERTS=DIR mounts another folder.

x-skyground: &skyground
  image: skyground:0.1.0
  build:
    context: ..
    dockerfile: docker/Dockerfile
    args:
      BASE_IMAGE: ${SKYGROUND_BASE_IMAGE:-python:3.11-slim}
  init: true  # signals reach python, zombies are reaped
  environment:
    SKYGROUND_LOG: INFO
  volumes:
    - runs:/runs
    - ${SKYGROUND_CERTS:-./certs}:/certs:ro

x-participant: &participant
  <<: *skyground
  depends_on:
    router:
      condition: service_healthy
    coordinator:
      condition: service_started
  # sh -c SCRIPT NAME FILE ARGV...: wait until FILE (the config the launcher writes) is
  # there, then exec ARGV (the participant runner).
  entrypoint:
    - sh
    - -c
    - 'until [ -s "$$1" ]; do sleep 0.5; done; shift; exec "$$@"'
    - wait-for-config

services:
  router:
    <<: *skyground
    # written by `skyground certs init`: TLS on 7447 only, the scenario's access control.
    # zenohd instead (same zenoh release as the eclipse-zenoh Python package): image
    # eclipse/zenoh:1.10.2, command ["-c", "/etc/zenoh/certs/zenohd.json5"]
    command: ["skyground", "router", "--config", "/etc/zenoh/certs/zenohd.json5"]
    volumes:
      - ${SKYGROUND_CERTS:-./certs}:/etc/zenoh/certs:ro
    ports:
      - "${SKYGROUND_ROUTER_PORT:-7447}:7447"  # TLS only: participants on other hosts connect to tls/<docker-host>:7447
    healthcheck:
      # a TLS client session with the router's own certificate reaches the router
      test: ["CMD", "skyground", "router", "--probe", "tls/127.0.0.1:7447", "--tls", "/etc/zenoh/certs"]
      interval: 2s
      timeout: 10s
      retries: 30
      start_period: 2s

  coordinator:
    <<: *skyground
    depends_on:
      router:
        condition: service_healthy
    stop_grace_period: 30s
    command:
      - skyground
      - run
      - /opt/skyground/scenarios/pingpong-split.toml
      - --connect
      - tls/router:7447
      - --tls
      - /certs
      - --out
      - /runs/pingpong
      - --no-progress

  charlie:
    <<: *participant
    command:
      - /runs/pingpong/logs/charlie.config.json
      - python
      - -m
      - bridge.runner
      - --config
      - /runs/pingpong/logs/charlie.config.json
      - --connect
      - tls/router:7447
      - --tls
      - /certs
      - --out-dir
      - /runs/pingpong

  delta:
    <<: *participant
    command:
      - /runs/pingpong/logs/delta.config.json
      - python
      - -m
      - bridge.runner
      - --config
      - /runs/pingpong/logs/delta.config.json
      - --connect
      - tls/router:7447
      - --tls
      - /certs
      - --out-dir
      - /runs/pingpong

volumes:
  runs:

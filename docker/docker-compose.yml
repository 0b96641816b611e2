# skyground across containers (or hosts): a zenoh router, the coordinator, and the
# participants that run outside the coordinator's container (docs/multihost.md, section 2
# and "Containers"). Accepted by Compose v2 and by docker-compose 1.29 (Debian bookworm):
# no top-level `name:` (1.29 refuses it), so give the project name with -p.
#
#   docker compose -p skyground -f docker/docker-compose.yml up --build --exit-code-from coordinator
#   docker cp "$(docker compose -p skyground -f docker/docker-compose.yml ps -q coordinator)":/runs/pingpong ./runs/
#   docker compose -p skyground -f docker/docker-compose.yml down -v   # before the next run
#
# (`docker-compose` for `docker compose` with 1.29; `docker cp` because 1.29 has no `cp`.)
# Without an image registry: SKYGROUND_BASE_IMAGE=skyground-base:bookworm (docker/build-base.sh).
# SKYGROUND_ROUTER_PORT=N publishes the router on host port N instead of 7447.
#
# The summary does not depend on how compose ends the run: --exit-code-from (which
# implies --abort-on-container-exit), `docker compose stop` and Ctrl-C all send the
# coordinator SIGTERM, which stops the run at a step boundary and writes summary.json
# (completed: false, stopped_by: "SIGTERM") within its stop_grace_period. The router has a
# healthcheck, and nothing that connects to it starts before it answers.
#
# The coordinator runs the pingpong scenario with charlie and delta marked external: its
# launcher spawns alpha and bravo in its own container, writes
# /runs/pingpong/logs/<name>.config.json for the others and waits for them to join
# (bus.join_timeout_s). The charlie and delta services wait for their config on the
# shared `runs` volume and join through the router. On a real second host, copy that
# config file over and run the same `python -m bridge.runner ...` command with
# --connect tcp/<docker-host-ip>:7447 (the router's published port). See docs/multihost.md.

x-skyground: &skyground
  image: skyground:0.1.0
  # Every skyground service names the build, so none of them tries to pull the image
  # (the second and later builds are cache hits).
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
    # `skyground router` (bridge/router.py) reads zenohd's own configuration file. The
    # alternative is zenohd itself, from the image of the same zenoh release as the
    # eclipse-zenoh Python package, with the same mount:
    #   image: eclipse/zenoh:1.10.2
    #   command: ["-c", "/etc/zenoh/zenohd.json5"]
    #   healthcheck: test: ["CMD", "nc", "-z", "127.0.0.1", "7447"]  (busybox nc of that image)
    command: ["skyground", "router", "--config", "/etc/zenoh/zenohd.json5"]
    volumes:
      - ./zenohd.json5:/etc/zenoh/zenohd.json5:ro
    ports:
      - "${SKYGROUND_ROUTER_PORT:-7447}:7447"  # participants on other hosts connect to tcp/<docker-host>:7447
    healthcheck:
      # healthy once a zenoh client session to the listen port reaches a router
      test: ["CMD", "skyground", "router", "--probe", "tcp/127.0.0.1:7447"]
      interval: 2s
      timeout: 10s
      retries: 30
      start_period: 2s

  coordinator:
    <<: *skyground
    depends_on:
      router:
        condition: service_healthy
    # SIGTERM stops the run and writes summary.json; the launcher then waits up to
    # GRACE_S + 3 s + 5 s for its children (bridge/launcher.py): more than compose's 10 s
    stop_grace_period: 30s
    command:
      - skyground
      - run
      - /opt/skyground/scenarios/pingpong-split.toml
      - --connect
      - tcp/router:7447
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
      - tcp/router:7447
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
      - tcp/router:7447
      - --out-dir
      - /runs/pingpong

volumes:
  runs:

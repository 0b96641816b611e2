# One image for every skyground process: coordinator (launcher) and participants.
# Build from the repository root:  docker build -f docker/Dockerfile -t skyground .
# (docker compose -f docker/docker-compose.yml build does the same.)
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /opt/skyground

# Project metadata first, then the five top-level packages (pyproject.toml lists them).
COPY pyproject.toml README.md ./
COPY bridge ./bridge
COPY vehicles ./vehicles
COPY channel ./channel
COPY mission ./mission
COPY skyground ./skyground
RUN pip install . \
    && python -c "import bridge.runner, mission.pingpong, skyground.cli, zenoh"

# Scenarios of the multi-host deployment (the bundled ones are installed with mission/).
COPY docker/scenarios ./scenarios

# Runs are written here; docker-compose.yml shares it between the coordinator and the
# external participants so that they find the config the launcher writes for them.
RUN mkdir -p /runs
WORKDIR /runs

# Not root: a simulation needs no privileges.
RUN useradd --create-home --uid 1000 skyground && chown skyground /runs
USER skyground

CMD ["skyground", "list"]

# One image for every skyground process: router, coordinator (launcher) and participants.
# Build from the repository root (docs/multihost.md, "Containers"):
#
#   docker build -f docker/Dockerfile -t skyground:0.1.0 .
#   docker build -f docker/Dockerfile --build-arg BASE_IMAGE=skyground-base:bookworm -t skyground:0.1.0 .
#
# BASE_IMAGE: any Debian-like image with python3 >= 3.11 and its venv module; without an
# image registry, docker/build-base.sh makes skyground-base:bookworm with debootstrap.
# Extra CA certificates for pip (a TLS-inspecting proxy): *.crt files in docker/build-ca/,
# used by the build stage only. A multi-stage build rather than a BuildKit secret, so the
# classic builder (docker-compose 1.29, docker build without BuildKit) builds it too.
ARG BASE_IMAGE=python:3.11-slim

FROM ${BASE_IMAGE} AS build
ENV PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1
RUN python3 -m venv /opt/skyground/venv
WORKDIR /src
COPY docker/build-ca ./build-ca
# Project metadata first, then the five top-level packages (pyproject.toml lists them).
COPY pyproject.toml README.md ./
COPY bridge ./bridge
COPY vehicles ./vehicles
COPY channel ./channel
COPY mission ./mission
COPY skyground ./skyground
RUN if ls build-ca/*.crt > /dev/null 2>&1; then \
        cat /etc/ssl/certs/ca-certificates.crt build-ca/*.crt > build-ca/bundle.pem \
        && export PIP_CERT="$PWD/build-ca/bundle.pem"; \
    fi \
    && /opt/skyground/venv/bin/pip install . \
    && /opt/skyground/venv/bin/python -c "import bridge.runner, mission.pingpong, skyground.cli, zenoh"

FROM ${BASE_IMAGE}
ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PATH=/opt/skyground/venv/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
# The installed project only: the build stage's sources and certificates stay behind.
COPY --from=build /opt/skyground/venv /opt/skyground/venv
# Scenarios of the multi-host deployment (the bundled ones are installed with mission/).
COPY docker/scenarios /opt/skyground/scenarios

# Runs are written here; the compose files share it between the coordinator and the
# external participants so that they find the config the launcher writes for them.
# Not root: a simulation needs no privileges.
RUN mkdir -p /runs \
    && useradd --create-home --uid 1000 skyground \
    && chown skyground /runs
WORKDIR /runs
USER skyground

CMD ["skyground", "list"]

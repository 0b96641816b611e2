#!/usr/bin/env bash
# A base image for docker/Dockerfile on a machine that reaches a Debian mirror but no image
# registry (docs/multihost.md, "Containers"): Debian bookworm with python3 (3.11), venv, pip
# and the CA certificates, made by debootstrap and `docker import`. Needs root, debootstrap
# and a running Docker engine.
#
#   docker/build-base.sh [IMAGE [MIRROR]]    default: skyground-base:bookworm, deb.debian.org
#   docker build -f docker/Dockerfile --build-arg BASE_IMAGE=skyground-base:bookworm -t skyground:0.1.0 .
#
# Does nothing when IMAGE exists already (remove it with `docker rmi IMAGE` to make it anew).
set -euo pipefail

image="${1:-skyground-base:bookworm}"
mirror="${2:-http://deb.debian.org/debian}"

if docker image inspect "$image" > /dev/null 2>&1; then
    echo "build-base: $image exists already" >&2
    exit 0
fi

root="$(mktemp -d)"
trap 'rm -rf --one-file-system "$root"' EXIT  # never into a /proc or /sys debootstrap left mounted
trap 'exit 1' INT TERM  # a stopped build leaves no half-made root file system behind
debootstrap --variant=minbase --include=python3,python3-venv,python3-pip,ca-certificates \
    bookworm "$root/rootfs" "$mirror" > "$root/debootstrap.log" 2>&1 \
    || { tail -n 20 "$root/debootstrap.log" >&2; exit 1; }
# the downloaded packages and the package lists are of no use in an image
rm -rf "$root"/rootfs/var/cache/apt/archives/*.deb "$root"/rootfs/var/lib/apt/lists/*
tar -C "$root/rootfs" --numeric-owner -c . \
    | docker import --change 'ENV LANG=C.UTF-8' \
        --change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' --change 'CMD ["python3"]' \
        --message "debootstrap --variant=minbase bookworm from $mirror (docker/build-base.sh)" - "$image"
echo "build-base: $image made from $mirror" >&2

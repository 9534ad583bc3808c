# smoothpath HTTP service: a small two-stage image (BuildKit: make image, or docker build).
#   docker build -t smoothpath:0.1.0 .
#   docker run --rm -p 8000:8000 smoothpath:0.1.0
#   docker run --rm -p 8000:8000 -e SMOOTHPATH_WORKERS=2 smoothpath:0.1.0
# BASE: the published python:3.11-slim by default, or any Debian-based image with python3 and its venv
# module, e.g. a Debian bookworm root file system with python3, python3-venv and python3-pip
# (make image-test bootstraps one where no image registry is reachable: docs/container.md).
# Behind a proxy whose certificate only the host trusts, hand pip the host's CA bundle as a build
# secret: it is mounted for the one install step and never written to a layer.
#   docker build --secret id=ca,src=/etc/ssl/certs/ca-certificates.crt -t smoothpath:0.1.0 .
# Stage "build" installs the project into a virtual environment; the final stage gets only
# that environment (no sources, no pip, no build tools) and runs it as a non-root user.
ARG BASE=python:3.11-slim

FROM ${BASE} AS build

ENV PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_NO_CACHE_DIR=1
# python3: a Debian python has no `python` command; inside the environment both names work.
RUN python3 -m venv /opt/smoothpath
ENV PATH=/opt/smoothpath/bin:$PATH

WORKDIR /src
COPY pyproject.toml README.md ./
COPY smoothpath ./smoothpath
COPY core ./core
COPY service ./service
COPY client ./client
# The Makefile's install command without the test extra, and not editable (no sources at run time);
# then the installers leave the environment.
RUN --mount=type=secret,id=ca \
    if [ -s /run/secrets/ca ]; then export PIP_CERT=/run/secrets/ca; fi \
 && python -m pip install --no-cache-dir . \
 && python -m pip uninstall --yes pip setuptools wheel

FROM ${BASE}

LABEL org.opencontainers.image.title=smoothpath
ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PATH=/opt/smoothpath/bin:$PATH

# The service's user and group (10001: deploy/'s runAsUser and runAsGroup). Then the base's own pip
# goes: a python.org build's with pip itself; a Debian python's is dpkg's (externally managed: pip
# refuses to touch it), so apt removes it with what it alone needed.
RUN groupadd --gid 10001 smoothpath \
 && useradd --create-home --uid 10001 --gid 10001 --shell /usr/sbin/nologin smoothpath \
 && if dpkg-query --show --showformat='${Status}' python3-pip 2>/dev/null | grep -q 'ok installed'; then \
        DEBIAN_FRONTEND=noninteractive apt-get purge --yes --quiet --auto-remove python3-pip python3-setuptools python3-wheel; \
    else \
        python3 -m pip uninstall --yes --root-user-action=ignore pip setuptools wheel; \
    fi \
 && ! python3 -m pip --version 2>/dev/null

COPY --from=build /opt/smoothpath /opt/smoothpath

USER 10001:10001
WORKDIR /home/smoothpath

# One worker by default: in Kubernetes the service scales by replicas (deploy/). Set
# SMOOTHPATH_WORKERS for more uvicorn workers in one container.
ENV SMOOTHPATH_HOST=0.0.0.0 \
    SMOOTHPATH_PORT=8000 \
    SMOOTHPATH_WORKERS=1
EXPOSE 8000

# No curl in the slim image: probe liveness with the standard library. The first probe runs one
# interval after the start (this builder has no --start-interval): healthy about 10 s after the start.
HEALTHCHECK --interval=10s --timeout=5s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import os, sys, urllib.request; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:%s/health' % os.environ.get('SMOOTHPATH_PORT', '8000'), timeout=4).status == 200 else 1)"]

# The server command, in this one place (deploy/ runs the image's CMD).
CMD ["smoothpath", "serve"]

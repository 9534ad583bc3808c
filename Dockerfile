# smoothpath HTTP service: a small two-stage image.
#   docker build -t smoothpath .
#   docker run --rm -p 8000:8000 smoothpath
#   docker run --rm -p 8000:8000 -e SMOOTHPATH_WORKERS=2 smoothpath
# Stage "build" installs the project into a virtual environment; the final stage gets only
# that environment (no sources, no pip, no build tools) and runs it as a non-root user.
FROM python:3.11-slim AS build

ENV PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_NO_CACHE_DIR=1
RUN python -m venv /opt/smoothpath
ENV PATH=/opt/smoothpath/bin:$PATH

WORKDIR /src
COPY pyproject.toml README.md ./
COPY smoothpath ./smoothpath
COPY core ./core
COPY service ./service
COPY client ./client
# The Makefile's install command without the test extra, and not editable (no sources at run time);
# then the installers leave the environment.
RUN python -m pip install --no-cache-dir . \
 && python -m pip uninstall --yes pip setuptools wheel

FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PATH=/opt/smoothpath/bin:$PATH

RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin smoothpath \
 && python -m pip uninstall --yes --root-user-action=ignore pip setuptools wheel

COPY --from=build /opt/smoothpath /opt/smoothpath

USER 10001
WORKDIR /home/smoothpath

# One worker by default: in Kubernetes the service scales by replicas (deploy/). Set
# SMOOTHPATH_WORKERS for more uvicorn workers in one container.
ENV SMOOTHPATH_HOST=0.0.0.0 \
    SMOOTHPATH_PORT=8000 \
    SMOOTHPATH_WORKERS=1
EXPOSE 8000

# No curl in the slim image: probe liveness with the standard library.
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import os, sys, urllib.request; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:%s/health' % os.environ.get('SMOOTHPATH_PORT', '8000'), timeout=4).status == 200 else 1)"]

CMD ["smoothpath", "serve"]

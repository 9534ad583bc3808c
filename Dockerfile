# smoothpath HTTP service.
#   docker build -t smoothpath .
#   docker run --rm -p 8000:8000 smoothpath
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin smoothpath

WORKDIR /app
COPY pyproject.toml README.md ./
COPY core ./core
COPY service ./service
# The same install command as the Makefile's, without the test extra.
RUN python -m pip install --no-cache-dir -e .

USER smoothpath

ENV SMOOTHPATH_HOST=0.0.0.0 \
    SMOOTHPATH_PORT=8000
EXPOSE 8000

# No curl in the slim image: probe liveness with the standard library.
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import os, sys, urllib.request; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:%s/health' % os.environ.get('SMOOTHPATH_PORT', '8000'), timeout=4).status == 200 else 1)"]

CMD ["python", "-m", "service"]

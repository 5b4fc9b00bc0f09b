# europa-nav demo image: the REST API (8000) and the viser console (8080) on site 1.
# The steps are those of `make demo` (a test checks that they agree): scripts/bootstrap.sh
# installs libusb (open3d) and the pinned Python deps into $VENV, then `rover demo` serves.
# Build from the repository root:  docker compose -f docker/compose.yml up
FROM python:3.11-slim-bookworm

ENV VENV=/opt/venv \
    PYTHONPATH=/app \
    PYTHONUNBUFFERED=1 \
    ROVER_HOST=0.0.0.0 \
    ROVER_PORT=8000 \
    ROVER_CONSOLE_PORT=8080 \
    ROVER_DB_PATH=/app/data/rover.sqlite3

WORKDIR /app
COPY pyproject.toml README.md Makefile ./
COPY scripts/ scripts/
COPY server/ server/
COPY web/ web/
RUN bash scripts/bootstrap.sh

EXPOSE 8000 8080
VOLUME ["/app/data", "/app/maps"]
HEALTHCHECK --interval=15s --timeout=5s --start-period=180s --retries=3 \
    CMD ["/opt/venv/bin/python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/v1/health', timeout=4)"]

# ROVER_HOST=0.0.0.0 needs ROVER_API_TOKEN: the server refuses to start without one.
CMD ["/opt/venv/bin/python", "-m", "server.cli.main", "demo"]

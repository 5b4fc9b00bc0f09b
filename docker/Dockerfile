# europa-nav demo image: the REST API (8000) and the viser console (8080).
# The steps are those of `make demo` (a test checks that they agree): scripts/bootstrap.sh
# installs libusb (open3d) and the pinned Python deps into $VENV, then `rover demo` serves.
# The build stage runs bootstrap in runtime mode (no dev tools, no browser); the runtime stage
# gets only that venv and the sources, and runs as the unprivileged user `rover`.
# Build from the repository root:  ROVER_API_TOKEN=<secret> docker compose -f docker/compose.yml up
FROM python:3.11-slim-bookworm AS build
ENV VENV=/opt/venv ROVER_RUNTIME=1
WORKDIR /app
COPY pyproject.toml README.md ./
COPY scripts/ scripts/
COPY server/ server/
RUN bash scripts/bootstrap.sh

FROM python:3.11-slim-bookworm AS runtime
RUN apt-get update -q \
    && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends libusb-1.0-0 \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --system --uid 10001 --create-home rover
ENV VENV=/opt/venv \
    PYTHONPATH=/app \
    PYTHONUNBUFFERED=1 \
    ROVER_HOST=0.0.0.0 \
    ROVER_PORT=8000 \
    ROVER_CONSOLE_PORT=8080 \
    ROVER_DB_PATH=/app/data/rover.sqlite3 \
    ROVER_CAMPAIGNS_DIR=/app/data/campaigns \
    EUROPA_MAP_CACHE=/app/maps/cache
WORKDIR /app
COPY --from=build /opt/venv /opt/venv
COPY server/ server/
COPY web/ web/
RUN mkdir -p /app/data /app/maps/cache && chown -R rover:rover /app/data /app/maps
USER rover

EXPOSE 8000 8080
VOLUME ["/app/data", "/app/maps"]
# Healthy = the API answers /api/v1/health and the console serves its page.
HEALTHCHECK --interval=15s --timeout=8s --start-period=180s --retries=3 \
    CMD ["/opt/venv/bin/python", "-m", "server.cli.main", "health"]
# SIGTERM: the server cancels the running mission and stops; compose waits stop_grace_period.
STOPSIGNAL SIGTERM

# ROVER_HOST=0.0.0.0 needs ROVER_API_TOKEN: the server refuses to start without one.
CMD ["/opt/venv/bin/python", "-m", "server.cli.main", "demo"]

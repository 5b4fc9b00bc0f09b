# One command serves the API and the console:
#   ROVER_API_TOKEN=<secret> [ROVER_SITE=2] docker compose -f docker/compose.yml up
# Reads need no token; changes (plans, missions, goals) need 'Authorization: Bearer <secret>'.
# Log in from a browser with http://127.0.0.1:8080/?token=<secret> (console) and
# http://127.0.0.1:8000/docs?token=<secret> (API docs).
services:
  rover:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: europa-nav:demo
    environment:
      ROVER_API_TOKEN: ${ROVER_API_TOKEN:?set ROVER_API_TOKEN; the server listens on the network}
      ROVER_SITE: ${ROVER_SITE:-1}
    ports:
      - "127.0.0.1:8000:8000"
      - "127.0.0.1:8080:8080"
    volumes:
      - rover-data:/app/data
      - rover-maps:/app/maps
    # >= ROVER_MISSION_STOP_TIMEOUT_S (20 s) + the shutdown grace (5 s): a running mission is
    # cancelled and recorded before docker kills the container.
    stop_grace_period: 30s
    restart: unless-stopped

volumes:
  rover-data:
  rover-maps:

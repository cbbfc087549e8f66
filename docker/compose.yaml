# docker compose -f docker/compose.yaml up
# Serves the data folder DATA (default: Debian's mricron templates) on http://localhost:8080.
# Edit configs/server-docker.json (token!) or mount another config over it.
services:
  raystream:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: raystream:latest
    ports:
      - "8080:8080"
    volumes:
      - ${DATA:-/usr/share/mricron/templates}:/data:ro
      - ../configs/server-docker.json:/opt/raystream/configs/server-docker.json:ro
    restart: unless-stopped
    healthcheck:
      test: ["CMD", "bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/8080 && printf 'GET /healthz HTTP/1.0\\r\\n\\r\\n' >&3 && grep -q ok <&3"]
      interval: 30s
      timeout: 5s

# Raystream on Debian 12, built from the same package list as ./setup.sh (multi-stage).
#   docker build -f docker/Dockerfile -t raystream .
#   docker run --rm -p 8080:8080 -v /usr/share/mricron/templates:/data:ro raystream
#   docker compose -f docker/compose.yaml up        (data folder and config mounted)
# The image serves on 0.0.0.0:8080, so a token is required: set it in the config.

FROM debian:bookworm AS build
COPY docker/packages.txt /tmp/packages.txt
RUN apt-get update && \
    awk '$1 == "build" || $1 == "run" || $1 == "web" {print $2}' /tmp/packages.txt | \
      xargs apt-get install -y && \
    rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
RUN cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF && \
    cmake --build build --target raystream
# The casting demo beside its scene (configs/scenes/casting.json).
RUN /usr/bin/python3 tests/data/make_casting.py configs/scenes/casting
# The particles demo beside its scene (configs/scenes/particles.json).
RUN /usr/bin/python3 tests/data/make_particles.py configs/scenes/particles/swirl.vtp.series \
      --count 30000 --steps 48 --box=-75,-107,-69.5,75,77.5,88 --missing 0.03
# The browser client (Vite 6 runs on Debian's Node.js 18).
RUN cd web && rm -rf node_modules dist && npm ci --no-audit --no-fund && npm run build

FROM debian:bookworm
COPY docker/packages.txt /tmp/packages.txt
# Runtime: the shared libraries of the build packages are pulled in by their -dev
# packages; installing the same list keeps one source of truth (smaller images can
# list runtime libraries separately later).
RUN apt-get update && \
    awk '$1 == "build" || $1 == "run" {print $2}' /tmp/packages.txt | \
      xargs apt-get install -y && \
    rm -rf /var/lib/apt/lists/*
COPY --from=build /src/build/bin/raystream /usr/local/bin/raystream
COPY --from=build /src/configs /opt/raystream/configs
# The license and the third-party notices travel with the binaries (THIRD_PARTY.md).
COPY LICENSE THIRD_PARTY.md CHANGELOG.md /opt/raystream/
COPY --from=build /src/web/dist /opt/raystream/web/dist
WORKDIR /opt/raystream
EXPOSE 8080
ENTRYPOINT ["raystream"]
CMD ["serve", "--config", "/opt/raystream/configs/server-docker.json"]

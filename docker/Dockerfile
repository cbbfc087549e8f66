# Raystream on Debian 12, built from the same package list as ./setup.sh.
#   docker build -f docker/Dockerfile -t raystream .
#   docker run --rm -v "$PWD/out:/out" raystream render --scene configs/scenes/default.json --out /out/x.png
# The server issue adds `serve` as the default command and a compose file.

FROM debian:bookworm AS build
COPY docker/packages.txt /tmp/packages.txt
RUN apt-get update && \
    awk '$1 == "build" || $1 == "run" {print $2}' /tmp/packages.txt | \
      xargs apt-get install -y && \
    rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
RUN cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF && \
    cmake --build build --target raystream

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
COPY configs /opt/raystream/configs
WORKDIR /opt/raystream
ENTRYPOINT ["raystream"]
CMD ["--help"]

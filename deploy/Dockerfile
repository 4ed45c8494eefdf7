# affordd in a container: built on Debian 12, run as a non-root user on a slim Debian 12 with
# only the shared libraries the binaries link (found with ldd in the build stage).
#   podman build -f deploy/Dockerfile -t affordd .        (or docker build)
#   podman run -p 50051:50051 -p 9464:9464 -v affordd-data:/var/lib/affordd \
#     -v ./tokens:/etc/affordd/tokens:ro affordd
# Beyond loopback affordd needs credentials, so the default command reads a tokens file
# (lines "admin SHA256HEX" / "robot SHA256HEX"; docs/security.md); pass other flags to replace
# it (e.g. --listen 0.0.0.0:50051 --allow-insecure-remote on a private network).

FROM debian:12 AS build
COPY deploy/install-deps.sh /src/deploy/install-deps.sh
RUN /src/deploy/install-deps.sh --no-browser
COPY . /src
RUN cmake -S /src -B /build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DAFFORD_BUILD_TESTS=OFF -DAFFORD_BUILD_BENCH=OFF \
 && cmake --build /build --target affordd affordd-analyse affordctl afford \
 && mkdir -p /out/bin \
 && cp /build/server/affordd /build/server/affordd-analyse /build/client/affordctl \
       /build/client/afford /out/bin/ \
 && strip --strip-debug /out/bin/*
# The packages that hold every shared library the binaries load (ldd names /lib paths that
# dpkg knows under /usr, or by their real file); a library no package holds fails the build.
RUN for lib in $(ldd /out/bin/* | awk '/=> \// {print $3}' | sort -u); do \
      dpkg -S "$lib" 2>/dev/null || dpkg -S "/usr$lib" 2>/dev/null \
        || dpkg -S "$(readlink -f "$lib")" 2>/dev/null \
        || { echo "no package holds $lib" >&2; exit 1; }; \
    done | cut -d: -f1 | sort -u > /out/runtime-packages.txt \
 && wc -l /out/runtime-packages.txt

FROM debian:12-slim
COPY --from=build /out/runtime-packages.txt /tmp/runtime-packages.txt
RUN apt-get update -qq \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      $(cat /tmp/runtime-packages.txt) \
 && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages.txt \
 && useradd --system --uid 10001 --home-dir /var/lib/affordd --create-home --shell /usr/sbin/nologin affordd
COPY --from=build /out/bin/ /usr/local/bin/
USER affordd
VOLUME /var/lib/affordd
EXPOSE 50051 9464
# The standard gRPC health check, through the project's own CLI.
HEALTHCHECK --interval=10s --timeout=5s --start-period=30s --retries=3 \
  CMD ["/usr/local/bin/affordctl", "--server", "127.0.0.1:50051", "health"]
ENTRYPOINT ["/usr/local/bin/affordd", "--db", "/var/lib/affordd/models.db"]
CMD ["--listen", "0.0.0.0:50051", "--metrics", "0.0.0.0:9464", "--tokens", "/etc/affordd/tokens"]

# syntax=docker/dockerfile:1
# The essgraph image: built on Debian bookworm, run on bookworm-slim. The context is the top of the
# repository (.dockerignore keeps build trees, outputs and .git out of it):
#
#   docker build -f docker/Dockerfile -t essgraph:0.1.0 .
#   scripts/image.sh        # the same with podman, where there is no Docker engine (docs/deploy.md)
#
# It holds essgraph-server (the entrypoint), essgraph-client (used by the health check), essgraph-load
# (the load generator) and the offline `essgraph` tool (used by the graph precomputation Job), plus jq
# (the Job and the init container read the datasets file with it). docs/deploy.md explains the rest.

# ---- build -------------------------------------------------------------------------------------------
FROM debian:bookworm AS build
ENV DEBIAN_FRONTEND=noninteractive
# One source of truth for the packages: scripts/packages.txt, installed by scripts/setup.sh exactly as
# on a developer machine (the test tests/deploy/check_deploy.py checks that this stays so).
COPY scripts/packages.txt scripts/setup.sh /src/scripts/
RUN /src/scripts/setup.sh && rm -rf /var/lib/apt/lists/*

COPY . /src
# The binaries the image carries, by CMake target name.
ARG ESSGRAPH_TARGETS="essgraph-server essgraph-client essgraph-load essgraph"
# Release with the project's CMake (the same configure as scripts/build.sh; tests, benchmarks and the preview page are not
# part of the image). ccache (from packages.txt) keeps its cache in a BuildKit cache mount.
RUN --mount=type=cache,target=/root/.cache/ccache \
    cmake -S /src -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release \
          -DESSGRAPH_BUILD_TESTS=OFF -DESSGRAPH_BUILD_BENCH=OFF -DESSGRAPH_BUILD_WEB=OFF \
 && cmake --build /build --target ${ESSGRAPH_TARGETS} \
 && mkdir -p /out/bin \
 && for t in ${ESSGRAPH_TARGETS}; do \
      f="$(find /build -type f -perm -u+x -name "$t" | head -n 1)"; \
      if [ -z "$f" ]; then echo "no binary for target $t" >&2; exit 1; fi; \
      install -m 0755 -s "$f" /out/bin/; \
    done

# ---- runtime -----------------------------------------------------------------------------------------
FROM debian:bookworm-slim AS runtime
# Runtime libraries only: the Debian packages that own the shared objects the binaries load (`ldd` of
# essgraph-server, essgraph-client and essgraph, mapped with `dpkg -S`; libc6, libstdc++6 and
# libgcc-s1 are already in the base image). check_deploy.py re-derives this list from the built binaries.
#   libgrpc++.so.1.51, libgrpc++_reflection  -> libgrpc++1.51
#   libgrpc.so.29, libgpr, libupb, libaddress_sorting -> libgrpc29
#   libprotobuf.so.32 -> libprotobuf32        libabsl_*.so.20220623 -> libabsl20220623
#   libre2.so.9 -> libre2-9    libcares.so.2 -> libc-ares2    libssl.so.3, libcrypto.so.3 -> libssl3
#   libz.so.1 -> zlib1g        libdraco.so.7 -> libdraco7     libOpenMeshCore.so.9.0 -> libopenmesh1
#   libspdlog.so.1.10 -> libspdlog1.10        libfmt.so.9 -> libfmt9
#   libprometheus-cpp-core/pull.so.1.0 -> libprometheus-cpp-core1.0, libprometheus-cpp-pull1.0
#   libcivetweb.so.1, libcivetweb-cpp.so.1 -> libcivetweb1 (the metrics endpoint's HTTP server)
# jq is a tool, not a library: deploy/base/scripts/graphs.sh reads the datasets file with it.
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      libgrpc++1.51 libgrpc29 libprotobuf32 libabsl20220623 libre2-9 libc-ares2 libssl3 zlib1g \
      libdraco7 libopenmesh1 libspdlog1.10 libfmt9 \
      libprometheus-cpp-core1.0 libprometheus-cpp-pull1.0 libcivetweb1 \
      jq \
 && rm -rf /var/lib/apt/lists/*

# A fixed numeric user (10001) so that Kubernetes' runAsNonRoot can verify it and fsGroup can match it.
RUN groupadd --system --gid 10001 essgraph \
 && useradd --system --uid 10001 --gid 10001 --home-dir /var/lib/essgraph --no-create-home \
            --shell /usr/sbin/nologin essgraph \
 && mkdir -p /var/lib/essgraph/cache /var/lib/essgraph/datasets /etc/essgraph \
 && printf '{"datasets": []}\n' > /etc/essgraph/datasets.json \
 && chown -R 10001:10001 /var/lib/essgraph

COPY --from=build /out/bin/ /usr/local/bin/
# Constraint files for essgraph-client / essgraph-load (README "Constraint files").
COPY --from=build /src/docs/examples/ /usr/share/essgraph/examples/

LABEL org.opencontainers.image.title="essgraph" \
      org.opencontainers.image.description="Essential-graph motion synthesis over gRPC (essgraph.v1)" \
      org.opencontainers.image.version="0.1.0"

USER 10001:10001
WORKDIR /var/lib/essgraph
# The store: cache/ holds the graph files (name-contenthash.esg, reloaded on restart, rebuilt when
# stale) and datasets/ the dataset files the datasets config names. Kubernetes mounts a volume at
# exactly this path (deploy/base/deployment.yaml).
VOLUME ["/var/lib/essgraph"]
EXPOSE 50051 9464

# SERVING only once every dataset's graph is ready; a first start that builds graphs takes minutes on
# large datasets, hence the long start period (failures during it do not count).
HEALTHCHECK --interval=10s --timeout=5s --start-period=300s --retries=3 \
  CMD ["essgraph-client", "--server", "localhost:50051", "health", "--deadline-s", "3"]

# The server handles SIGTERM itself (health NOT_SERVING, in-flight streams get --shutdown-grace, then
# exit) and starts no children, so it runs as PID 1 without an init.
ENTRYPOINT ["essgraph-server"]
CMD ["--listen", "0.0.0.0:50051", "--metrics-listen", "0.0.0.0:9464", "--cache-dir", "/var/lib/essgraph/cache", \
     "--datasets", "/etc/essgraph/datasets.json", "--shutdown-grace", "25"]

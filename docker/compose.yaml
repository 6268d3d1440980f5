# essgraph on one machine: the server with its graph store on a named volume, and, on demand, the load
# generator against it. From the top of the repository:
#
#   docker compose -f docker/compose.yaml up --build -d server     # build the image, start the server
#   docker compose -f docker/compose.yaml ps                       # "healthy" once every graph is ready
#   docker compose -f docker/compose.yaml --profile load run --rm load          # 60 s of load, JSON out
#   ESSGRAPH_LOAD_CONCURRENCY=16 docker compose -f docker/compose.yaml --profile load run --rm load
#   docker compose -f docker/compose.yaml down                     # SIGTERM: drains, then stops
#
# The store volume keeps the graphs (cache/) across restarts: the second start skips the graph build.
# To serve more datasets, put their files in the volume's datasets/ folder and mount a datasets file
# listing them by absolute path, for example {"datasets": [{"name": "crane",
# "spec": "/var/lib/essgraph/datasets/crane.esd"}]}, at /etc/essgraph/datasets.json.
name: essgraph

services:
  server:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: essgraph:0.1.0
    command:
      - --listen
      - 0.0.0.0:50051
      - --metrics-listen
      - 0.0.0.0:9464
      - --cache-dir
      - /var/lib/essgraph/cache
      - --datasets
      - /etc/essgraph/datasets.json
      - --max-streams
      - "64"
      - --encode-cache-mb
      - "128"
      - --shutdown-grace
      - "25"
    ports:
      - "50051:50051"
      - "9464:9464"     # Prometheus metrics, /metrics
    volumes:
      - store:/var/lib/essgraph
    # The server's grace (25 s) plus its 1 s forced stop and exit, with margin.
    stop_grace_period: 35s
    # Sized like one Kubernetes replica (docs/deploy.md, "Capacity planning").
    cpus: 2
    mem_limit: 512m
    restart: unless-stopped
    # The health check is the image's: essgraph-client ... health (SERVING only when every graph is ready).

  load:
    image: essgraph:0.1.0
    profiles: ["load"]
    entrypoint: ["essgraph-load"]
    command:
      - --server
      - server:50051
      - --dataset
      - ${ESSGRAPH_LOAD_DATASET:-builtin}
      - --path
      - ${ESSGRAPH_LOAD_PATH:-/usr/share/essgraph/examples/walk_then_run.json}
      - --concurrency
      - ${ESSGRAPH_LOAD_CONCURRENCY:-64}
      - --connections
      - ${ESSGRAPH_LOAD_CONNECTIONS:-4}
      - --duration
      - ${ESSGRAPH_LOAD_DURATION:-60}
      - --json
    depends_on:
      server:
        condition: service_healthy
    # The image's health check asks a server on localhost; the load container has none.
    healthcheck:
      disable: true

volumes:
  store: {}

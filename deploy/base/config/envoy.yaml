# Envoy (v1.31) in front of essgraph-server: gRPC over h2c on :8080, every call balanced on its own.
#
# Routing by dataset: clients set the request header (gRPC metadata)
#     x-essgraph-dataset: <the SynthesizeRequest's dataset name>
# on Synthesize and GetDataset calls. Envoy cannot read the protobuf body, so the header carries the key.
# The route hashes it onto a ring of the healthy replicas: all streams of one dataset go to the same
# replica, whose encoded-frame cache and CPU caches then hold that dataset's frames, until that replica
# carries more than 1.5x the average number of open streams (hash_balance_factor 150, "consistent
# hashing with bounded loads"); the next replicas on the ring take the overflow. So a dataset is hot on a
# few replicas, the number growing with its load. A call without the header is placed at random.
#
# Replicas are found through the headless Service essgraph-headless (one DNS record per ready pod,
# refreshed every 5 s) and health-checked with grpc.health.v1: a replica that answers NOT_SERVING
# (graphs loading, or SIGTERM received) gets no new call; its open streams carry on.
admin:
  # Reachable only through `kubectl port-forward` (it can stop Envoy: never expose it).
  address:
    socket_address: { address: 127.0.0.1, port_value: 9901 }

# The cap on client connections: gRPC 1.51 (the servers' library) has no per-server connection limit,
# so the router holds it. Past 10,000 open downstream connections Envoy accepts and closes new ones at
# once; existing connections and their streams go on.
overload_manager:
  resource_monitors:
    - name: envoy.resource_monitors.global_downstream_max_connections
      typed_config:
        "@type": type.googleapis.com/envoy.extensions.resource_monitors.downstream_connections.v3.DownstreamConnectionsConfig
        max_active_downstream_connections: 10000

static_resources:
  listeners:
    - name: grpc
      address:
        socket_address: { address: 0.0.0.0, port_value: 8080 }
      filter_chains:
        - filters:
            - name: envoy.filters.network.http_connection_manager
              typed_config:
                "@type": type.googleapis.com/envoy.extensions.filters.network.http_connection_manager.v3.HttpConnectionManager
                stat_prefix: essgraph
                # h2c for gRPC; HTTP/1.1 for the kubelet's GET /healthz.
                codec_type: AUTO
                # A stream whose client reads nothing for 5 minutes is reset (the server holds one
                # frame per stream at most, but the admission slot is worth freeing).
                stream_idle_timeout: 300s
                # A client connection without a stream for 60 s is closed (GOAWAY), as the servers'
                # --max-connection-idle does: idle clients hold no sockets.
                common_http_protocol_options:
                  idle_timeout: 60s
                http2_protocol_options:
                  max_concurrent_streams: 1024
                access_log:
                  - name: envoy.access_loggers.stdout
                    typed_config:
                      "@type": type.googleapis.com/envoy.extensions.access_loggers.stream.v3.StdoutAccessLog
                route_config:
                  name: essgraph
                  virtual_hosts:
                    - name: essgraph
                      domains: ["*"]
                      # Browsers (the preview page, web/) call from another origin: CORS for gRPC-Web.
                      # Restrict allow_origin_string_match to the page's origin in production.
                      typed_per_filter_config:
                        envoy.filters.http.cors:
                          "@type": type.googleapis.com/envoy.extensions.filters.http.cors.v3.CorsPolicy
                          allow_origin_string_match:
                            - safe_regex: { regex: ".*" }
                          allow_methods: "POST, OPTIONS"
                          allow_headers: "content-type, x-grpc-web, x-user-agent, grpc-timeout, authorization, x-essgraph-dataset"
                          expose_headers: "grpc-status, grpc-message"
                          max_age: "86400"
                      routes:
                        # gRPC, and gRPC-Web from browsers (the grpc_web filter below turns it into
                        # gRPC; no `grpc: {}` match, so that its CORS preflight and content type route too).
                        - match:
                            prefix: "/essgraph.v1.EssGraph/"
                          route:
                            cluster: essgraph
                            # Streams last as long as the client reads: no route timeout (the default
                            # 15 s would cut every stream longer than that).
                            timeout: 0s
                            hash_policy:
                              - header:
                                  header_name: x-essgraph-dataset
                            # A stream refused before its first message (RESOURCE_EXHAUSTED at the
                            # --max-streams cap, UNAVAILABLE while draining or loading) is retried on
                            # another replica. Nothing is retried once a frame has been forwarded.
                            retry_policy:
                              retry_on: "resource-exhausted,unavailable,connect-failure,refused-stream"
                              num_retries: 2
                              retry_host_predicate:
                                - name: envoy.retry_host_predicates.previous_hosts
                                  typed_config:
                                    "@type": type.googleapis.com/envoy.extensions.retry.host.previous_hosts.v3.PreviousHostsPredicate
                              host_selection_retry_max_attempts: 5
                        # grpc.health.v1 and server reflection: any replica.
                        - match:
                            prefix: "/grpc."
                            grpc: {}
                          route:
                            cluster: essgraph
                            timeout: 30s
                http_filters:
                  - name: envoy.filters.http.health_check
                    typed_config:
                      "@type": type.googleapis.com/envoy.extensions.filters.http.health_check.v3.HealthCheck
                      pass_through_mode: false
                      headers:
                        - name: ":path"
                          string_match: { exact: "/healthz" }
                  # gRPC-Web (application/grpc-web+proto from browsers) to gRPC, the same protocol
                  # essgraph-web speaks locally; then CORS for the page's origin.
                  - name: envoy.filters.http.grpc_web
                    typed_config:
                      "@type": type.googleapis.com/envoy.extensions.filters.http.grpc_web.v3.GrpcWeb
                  - name: envoy.filters.http.cors
                    typed_config:
                      "@type": type.googleapis.com/envoy.extensions.filters.http.cors.v3.Cors
                  - name: envoy.filters.http.router
                    typed_config:
                      "@type": type.googleapis.com/envoy.extensions.filters.http.router.v3.Router

  clusters:
    - name: essgraph
      type: STRICT_DNS
      dns_lookup_family: V4_PREFERRED
      dns_refresh_rate: 5s
      respect_dns_ttl: true
      connect_timeout: 2s
      lb_policy: RING_HASH
      ring_hash_lb_config:
        minimum_ring_size: 1024
        hash_function: XX_HASH
      common_lb_config:
        # Never route to replicas known to be NOT_SERVING, even when most are (the default would,
        # below 50 % healthy); the caller gets UNAVAILABLE and retries instead.
        healthy_panic_threshold: { value: 0 }
        consistent_hashing_lb_config:
          hash_balance_factor: 150
      circuit_breakers:
        thresholds:
          # Envoy's defaults (1024 requests, 3 concurrent retries) are below what 10 replicas of 64
          # streams and a burst of refused streams need.
          - max_connections: 10000
            max_pending_requests: 1024
            max_requests: 10000
            max_retries: 64
      typed_extension_protocol_options:
        envoy.extensions.upstreams.http.v3.HttpProtocolOptions:
          "@type": type.googleapis.com/envoy.extensions.upstreams.http.v3.HttpProtocolOptions
          explicit_http_config:
            http2_protocol_options:
              # Finds a replica that vanished without closing its connections (node failure).
              connection_keepalive:
                interval: 30s
                timeout: 5s
      health_checks:
        - timeout: 2s
          interval: 5s
          no_traffic_interval: 5s
          unhealthy_threshold: 1
          healthy_threshold: 1
          grpc_health_check: {}
      load_assignment:
        cluster_name: essgraph
        endpoints:
          - lb_endpoints:
              - endpoint:
                  address:
                    # The headless Service of deploy/base/service-headless.yaml, same namespace.
                    socket_address: { address: essgraph-headless, port_value: 50051 }

# essgraph-server replicas. Every replica serves every dataset of the datasets ConfigMap; health is
# NOT_SERVING until all their graphs are ready, so the gRPC readiness probe keeps a replica out of the
# Services until then. Where each number comes from: docs/deploy.md, "Capacity planning" and
# "Shutdown and probes".
apiVersion: apps/v1
kind: Deployment
metadata:
  name: essgraph-server
  labels:
    app.kubernetes.io/name: essgraph
    app.kubernetes.io/component: server
spec:
  # No replicas field: the HorizontalPodAutoscaler (hpa.yaml, minReplicas 2) owns the count, and an
  # apply must not reset it.
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app.kubernetes.io/name: essgraph
      app.kubernetes.io/component: server
  strategy:
    type: RollingUpdate
    rollingUpdate:
      # A new replica is ready (graphs loaded) before an old one goes: capacity never drops.
      maxSurge: 1
      maxUnavailable: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: essgraph
        app.kubernetes.io/component: server
      # Prometheus' kubernetes_sd pod role with the usual relabelling scrapes these (docs/deploy.md "Metrics").
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
        prometheus.io/path: /metrics
    spec:
      serviceAccountName: essgraph
      automountServiceAccountToken: false
      # preStop sleep (10 s) + --shutdown-grace (25 s) + the server's 1 s forced stop + exit, with margin.
      terminationGracePeriodSeconds: 45
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        fsGroupChangePolicy: OnRootMismatch
        seccompProfile:
          type: RuntimeDefault
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: essgraph
              app.kubernetes.io/component: server
      initContainers:
        # Waits until the precompute Job has put every dataset's graph in the store, so that replicas
        # never all build the same graph at once; gives up after ESSGRAPH_WAIT_TIMEOUT_S (the server
        # then builds what is missing itself, as on a single machine).
        - name: wait-for-graphs
          image: essgraph:0.1.0
          imagePullPolicy: IfNotPresent
          command: ["bash", "/opt/essgraph/scripts/graphs.sh", "wait"]
          env:
            - name: ESSGRAPH_WAIT_TIMEOUT_S
              value: "1800"
          resources:
            requests:
              cpu: 100m
              memory: 128Mi
            limits:
              cpu: "1"
              # It loads each dataset once to hash its content: as much as the server's datasets.
              memory: 512Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: store
              mountPath: /var/lib/essgraph
              readOnly: true
            - name: datasets-config
              mountPath: /etc/essgraph
              readOnly: true
            - name: scripts
              mountPath: /opt/essgraph/scripts
              readOnly: true
      containers:
        - name: server
          image: essgraph:0.1.0
          imagePullPolicy: IfNotPresent
          args:
            - --listen
            - 0.0.0.0:50051
            - --cache-dir
            - /var/lib/essgraph/cache
            - --datasets
            - /etc/essgraph/datasets.json
            # No server reflection in the cluster (grpcurl against a local server still has it).
            - --reflection
            - "off"
            # The issue-6 goal: 64 concurrent streams on 2 cores; more get RESOURCE_EXHAUSTED at once
            # (Envoy then retries them on another replica).
            - --max-streams
            - "64"
            # Bounded so that the memory limit holds (the server's default is 256 MiB).
            - --encode-cache-mb
            - "128"
            - --shutdown-grace
            - "25"
            # Plan searches on as many threads as the CPU limit (below); they run at a lower priority
            # than frame writing, so a burst of plans never stalls the streams in flight.
            - --plan-threads
            - "2"
            # GOAWAY after 5 minutes (streams in flight get 30 s, three times a 10 s clip): clients
            # that balance per connection (the headless Service's round robin) re-resolve and reach
            # replicas added by the autoscaler; Envoy is unaffected.
            - --max-connection-age
            - "300"
            - --max-connection-age-grace
            - "30"
            # Prometheus metrics over HTTP (plaintext; the NetworkPolicy admits only the monitoring namespace).
            - --metrics-listen
            - 0.0.0.0:9464
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
            - name: metrics
              containerPort: 9464
              protocol: TCP
          # Native gRPC probes on grpc.health.v1 (service ""). The server answers NOT_SERVING until
          # every graph is ready and again from SIGTERM on.
          #
          # startupProbe: while it has not succeeded, liveness and readiness are not run, so a replica
          # that builds a graph (NOT_SERVING) is never killed for it. Budget: 360 x 5 s = 30 min, far
          # above a build from nothing of the built-in character (12-42 s measured) and a load from the
          # store (0.6 s); raise it for datasets whose graph a replica might have to build itself.
          startupProbe:
            grpc:
              port: 50051
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 360
          # readiness: out of the Services as soon as it is NOT_SERVING (asked for the synthesis
          # service by name; the server reports it together with "").
          readinessProbe:
            grpc:
              port: 50051
              service: essgraph.v1.EssGraph
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 2
            successThreshold: 1
          # liveness: a server that stops answering is restarted. Its failure window (4 x 10 s) is longer
          # than the drain after SIGTERM (25 s + 1 s), so it cannot cut a drain short either.
          livenessProbe:
            grpc:
              port: 50051
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 4
          lifecycle:
            preStop:
              # Runs before SIGTERM, while the server still serves: the pod is already out of the
              # EndpointSlices; this gives kube-proxy, DNS (TTL 5 s), Envoy (DNS refresh 5 s) and
              # clients' resolvers time to drop it. Then SIGTERM: NOT_SERVING, drain, exit.
              exec:
                command: ["sleep", "10"]
          resources:
            # Requests = limits: Guaranteed QoS. 2 CPUs: the machine the figures are measured on.
            # Memory: 100 MB resident at idle with the built-in character (measured, GetServerStats),
            # 128 MiB encoded-frame cache, per-stream memory x 64 streams (0.1-0.2 MB each, BENCHMARKS.md
            # "Service under load"); 220 MB peak while a replica builds the built-in graph itself
            # (measured; no streams run then). Add each further dataset's frames and graph.
            requests:
              cpu: "2"
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 512Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: store
              mountPath: /var/lib/essgraph
            - name: datasets-config
              mountPath: /etc/essgraph
              readOnly: true
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: store
          persistentVolumeClaim:
            claimName: essgraph-store
        - name: datasets-config
          configMap:
            name: essgraph-datasets
        - name: scripts
          configMap:
            name: essgraph-scripts
            defaultMode: 0555
        - name: tmp
          emptyDir:
            sizeLimit: 64Mi

# The sharded precompute, step 2: waits for every shard of step 1 (job-distances.yaml), builds the graph
# from them (`essgraph graph build --distances DIR`) into the store where the servers look for it, the
# same file a one-pod build writes (bit for bit: tests/e2e/sharded_build_test.sh).
apiVersion: batch/v1
kind: Job
metadata:
  name: essgraph-assemble
  labels:
    app.kubernetes.io/name: essgraph
    app.kubernetes.io/component: precompute-assemble
spec:
  completions: 1
  parallelism: 1
  backoffLimit: 4
  template:
    metadata:
      labels:
        app.kubernetes.io/name: essgraph
        app.kubernetes.io/component: precompute-assemble
    spec:
      restartPolicy: Never
      serviceAccountName: essgraph
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        fsGroupChangePolicy: OnRootMismatch
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: assemble
          image: essgraph:0.1.0
          imagePullPolicy: IfNotPresent
          command: ["bash", "/opt/essgraph/scripts/graphs.sh", "assemble"]
          env:
            # Which dataset: its index in the datasets ConfigMap (0 = the built-in character, i >= 1 =
            # entry i-1), as for essgraph-precompute.
            - name: ESSGRAPH_SHARD_DATASET
              value: "0"
            - name: ESSGRAPH_SHARDS
              value: "8"
            # The build uses this many threads (the tool's default would be every core of the node,
            # not the container's share).
            - name: ESSGRAPH_THREADS
              valueFrom:
                resourceFieldRef:
                  containerName: assemble
                  resource: limits.cpu
                  divisor: "1"
          resources:
            # The whole matrix in memory (2 N^2 bytes packed, 4 N^2 expanded) plus the all-pairs tables.
            requests:
              cpu: "2"
              memory: 4Gi
            limits:
              cpu: "2"
              memory: 4Gi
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
            - name: scripts
              mountPath: /opt/essgraph/scripts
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

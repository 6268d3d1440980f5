# The sharded precompute, step 1: one dataset's pose distances as an Indexed Job, shard
# JOB_COMPLETION_INDEX of ESSGRAPH_SHARDS per pod (`essgraph graph distances --shards N`), each shard a
# checksummed file on the shared store (deploy/base/scripts/graphs.sh distances). A pod that dies leaves no
# partial shard; its retry computes only what is missing. Step 2 is job-assemble.yaml.
apiVersion: batch/v1
kind: Job
metadata:
  name: essgraph-distances
  labels:
    app.kubernetes.io/name: essgraph
    app.kubernetes.io/component: precompute-shards
spec:
  completionMode: Indexed
  # THE KNOB: the number of shards. completions, parallelism and ESSGRAPH_SHARDS below must be equal
  # (check_deploy.py checks it); docs/deploy.md "Sharded precompute" says how many for how many frames.
  completions: 8
  parallelism: 8
  backoffLimit: 4
  template:
    metadata:
      labels:
        app.kubernetes.io/name: essgraph
        app.kubernetes.io/component: precompute-shards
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
        - name: distances
          image: essgraph:0.1.0
          imagePullPolicy: IfNotPresent
          command: ["bash", "/opt/essgraph/scripts/graphs.sh", "distances"]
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
                  containerName: distances
                  resource: limits.cpu
                  divisor: "1"
          resources:
            # A shard of an N-frame, F-triangle dataset in S shards: N^2 F / (2 S) triangle pairs at about
            # 4e8 per second per core (AVX-512; 3e8 with AVX2, BENCHMARKS.md "Pose distance"); memory: the
            # shard's rows (2 N^2 / S bytes) and the features within the 1 GB default budget.
            requests:
              cpu: "2"
              memory: 2Gi
            limits:
              cpu: "2"
              memory: 2Gi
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

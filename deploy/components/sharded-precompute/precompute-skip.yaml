# The per-dataset precompute (deploy/base/job-precompute.yaml) leaves this dataset to the sharded Jobs.
apiVersion: batch/v1
kind: Job
metadata:
  name: essgraph-precompute
spec:
  template:
    spec:
      containers:
        - name: precompute
          env:
            - name: ESSGRAPH_SHARDED_DATASET
              value: "0"

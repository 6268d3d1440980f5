# The sharded precompute (docs/deploy.md, "Sharded precompute"): one dataset's pose distances spread over
# the pods of an Indexed Job, then one Job that assembles them and writes the graph into the store, where
# the per-dataset precompute would have written it (that Job then skips the dataset). Add it to the
# overlay that generates the datasets ConfigMap (deploy/overlays/example), not to one above it: kustomize
# rewrites the generated names only within that layer:
#   components:
#     - ../../components/sharded-precompute
# Knobs, with a patch in the overlay or here: the dataset (its index: ESSGRAPH_SHARD_DATASET of both Jobs,
# ESSGRAPH_SHARDED_DATASET of essgraph-precompute) and the shard count (completions, parallelism and
# ESSGRAPH_SHARDS of job-distances.yaml, ESSGRAPH_SHARDS of job-assemble.yaml). check_deploy.py checks
# that they agree.
apiVersion: kustomize.config.k8s.io/v1alpha1
kind: Component

resources:
  - job-distances.yaml
  - job-assemble.yaml

patches:
  - path: precompute-skip.yaml

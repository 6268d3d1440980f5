# Example overlay: a small cluster (a single node, e.g. kind or minikube, with the image loaded as
# essgraph:0.1.0) serving the built-in character and the crane capture. Steps: docs/deploy.md.
#   kubectl kustomize deploy/overlays/example      # render
#   kubectl apply -k deploy/overlays/example       # apply
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization

namespace: essgraph-example

resources:
  - namespace.yaml
  - ../../base

configMapGenerator:
  # builtin + crane (its .esd is copied into the store first: docs/deploy.md, step 3).
  - name: essgraph-datasets
    behavior: replace
    files:
      - datasets.json

secretGenerator:
  # Bearer tokens of the servers (--auth-tokens; docs/security.md). The example's token is public: replace
  # tokens.json (or create the Secret yourself and drop this generator) before the cluster is reachable.
  - name: essgraph-tokens
    files:
      - tokens.json

images:
  # Where your build of docker/Dockerfile lives (kind: `kind load docker-image essgraph:0.1.0`).
  - name: essgraph
    newName: essgraph
    newTag: 0.1.0

patches:
  - path: patches/store.yaml
  - path: patches/precompute.yaml
  - path: patches/server.yaml
  - path: patches/hpa.yaml
  - path: patches/tokens.yaml
    target:
      kind: Deployment
      name: essgraph-server

# Who may call essgraph. Namespaces that should call it carry the label essgraph.io/client=true
#   kubectl label namespace game-backend essgraph.io/client=true
# Only the gRPC ports (and the servers' metrics port, for namespaces labelled essgraph.io/monitoring=true)
# are admitted; everything else of essgraph (the precompute Job's pods) admits
# nothing. Probes come from the kubelet on the node, which network policies do not filter on the
# common CNIs (Calico, Cilium); egress is left open (the pods make no outbound calls but DNS).
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: essgraph-server
  labels:
    app.kubernetes.io/name: essgraph
    app.kubernetes.io/component: server
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: essgraph
      app.kubernetes.io/component: server
  policyTypes: ["Ingress"]
  ingress:
    - from:
        # The Envoy routers of this namespace...
        - podSelector:
            matchLabels:
              app.kubernetes.io/name: essgraph
              app.kubernetes.io/component: router
        # ...and clients balancing over the headless Service themselves.
        - namespaceSelector:
            matchLabels:
              essgraph.io/client: "true"
      ports:
        - protocol: TCP
          port: 50051
    # Prometheus, from namespaces labelled essgraph.io/monitoring=true, scrapes the metrics port only.
    - from:
        - namespaceSelector:
            matchLabels:
              essgraph.io/monitoring: "true"
      ports:
        - protocol: TCP
          port: 9464
---
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: essgraph-router
  labels:
    app.kubernetes.io/name: essgraph
    app.kubernetes.io/component: router
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: essgraph
      app.kubernetes.io/component: router
  policyTypes: ["Ingress"]
  ingress:
    - from:
        - namespaceSelector:
            matchLabels:
              essgraph.io/client: "true"
      ports:
        - protocol: TCP
          port: 8080
---
# Default deny for the rest of essgraph's pods (the policies add up: the two above still admit theirs).
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: essgraph-default-deny
  labels:
    app.kubernetes.io/name: essgraph
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: essgraph
  policyTypes: ["Ingress"]

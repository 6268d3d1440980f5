# Bearer tokens (docs/security.md): the essgraph-tokens Secret (generated from tokens.json in this
# overlay; create your own with `kubectl create secret generic essgraph-tokens --from-file=tokens.json`)
# is mounted read-only and named by --auth-tokens. Envoy forwards the authorization header unchanged.
- op: add
  path: /spec/template/spec/containers/0/args/-
  value: --auth-tokens
- op: add
  path: /spec/template/spec/containers/0/args/-
  value: /etc/essgraph/tokens/tokens.json
- op: add
  path: /spec/template/spec/containers/0/volumeMounts/-
  value:
    name: tokens
    mountPath: /etc/essgraph/tokens
    readOnly: true
- op: add
  path: /spec/template/spec/volumes/-
  value:
    name: tokens
    secret:
      secretName: essgraph-tokens
      defaultMode: 0440

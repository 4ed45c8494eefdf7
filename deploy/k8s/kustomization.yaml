# An affordd fleet on Kubernetes: one writer (StatefulSet with its database on a volume) and
# read replicas (Deployment, scaled on CPU) that copy the writer's database and serve
# recognition. kubectl apply -k deploy/k8s  (after creating the tokens secret:
#   kubectl create secret generic affordd-tokens --from-file=tokens --from-file=replica-token)
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - writer.yaml
  - replicas.yaml
  - autoscaler.yaml
labels:
  - pairs:
      app.kubernetes.io/part-of: affordd

# kubectl apply -k deploy/k8s   (to run another image: kustomize edit set image localhost/discern:0.1.0=REG/discern:TAG)
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - deployment.yaml
  - hpa.yaml
  - pvc.yaml
  - service.yaml

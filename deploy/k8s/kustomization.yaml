# kubectl apply -k deploy/k8s   (after creating the dsond-token secret and
# the dsond-content claim; see deployment.yaml)
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - configmap.yaml
  - deployment.yaml
  - writer.yaml
  - service.yaml
  - service-writer.yaml
  - pdb.yaml
  - hpa.yaml
images:
  - name: dsond
    newTag: 0.1.0

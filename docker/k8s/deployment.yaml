apiVersion: apps/v1
kind: Deployment
metadata:
  name: evtorqued
  labels: {app: evtorqued}
spec:
  replicas: 3
  selector:
    matchLabels: {app: evtorqued}
  template:
    metadata:
      labels: {app: evtorqued}
    spec:
      securityContext: {runAsNonRoot: true}
      containers:
        - name: evtorqued
          image: evtorque:latest
          ports: [{containerPort: 8080}]
          readinessProbe:
            httpGet: {path: /api/v1/health, port: 8080}
            periodSeconds: 5
          livenessProbe:
            httpGet: {path: /api/v1/health, port: 8080}
            periodSeconds: 10
          resources:
            requests: {cpu: "1", memory: 128Mi}
            limits: {cpu: "2", memory: 512Mi}
          volumeMounts: [{name: cache, mountPath: /var/lib/evtorque}]
      volumes:
        - name: cache
          emptyDir: {}

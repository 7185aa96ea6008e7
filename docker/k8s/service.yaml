apiVersion: v1
kind: Service
metadata:
  name: evtorqued
spec:
  selector: {app: evtorqued}
  ports:
    - port: 8080
      targetPort: 8080

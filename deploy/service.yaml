apiVersion: v1
kind: Service
metadata:
  name: smoothpath
  labels:
    app.kubernetes.io/name: smoothpath
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: smoothpath
  ports:
    - name: http
      port: 80
      targetPort: http
      protocol: TCP

# The writer: registers, labels and trains; serves its own database and its snapshots.
apiVersion: v1
kind: Service
metadata:
  name: affordd-writer
spec:
  selector:
    app.kubernetes.io/name: affordd-writer
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
    - name: metrics
      port: 9464
      targetPort: metrics
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: affordd-writer
spec:
  serviceName: affordd-writer
  replicas: 1  # one writer: SQLite has one writing process
  selector:
    matchLabels:
      app.kubernetes.io/name: affordd-writer
  template:
    metadata:
      labels:
        app.kubernetes.io/name: affordd-writer
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      terminationGracePeriodSeconds: 30
      containers:
        - name: affordd
          image: affordd:latest  # built from deploy/Dockerfile
          args:
            - --listen=0.0.0.0:50051
            - --db=/var/lib/affordd/models.db
            - --metrics=0.0.0.0:9464
            - --tokens=/etc/affordd/tokens
            - --log-format=json
          ports:
            - name: grpc
              containerPort: 50051
            - name: metrics
              containerPort: 9464
          readinessProbe:
            grpc:
              port: 50051
            periodSeconds: 5
          livenessProbe:
            grpc:
              port: 50051
            initialDelaySeconds: 30
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests:
              cpu: "1"
              memory: 2Gi
            limits:
              memory: 8Gi  # mesh analysis runs in a child limited to 4 GiB
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: data
              mountPath: /var/lib/affordd
            - name: tokens
              mountPath: /etc/affordd
              readOnly: true
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tokens
          secret:
            secretName: affordd-tokens
        - name: tmp
          emptyDir: {}
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 10Gi

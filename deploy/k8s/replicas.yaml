# Read replicas: each keeps a local copy of the writer's newest snapshot and serves
# recognition from it; ready (gRPC health SERVING) only once the first copy is loaded.
apiVersion: v1
kind: Service
metadata:
  name: affordd-replicas
spec:
  # Headless: robots resolve every replica and balance their calls themselves
  # (gRPC "dns:///affordd-replicas:50051" with the round_robin policy).
  clusterIP: None
  selector:
    app.kubernetes.io/name: affordd-replica
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: affordd-replica
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: affordd-replica
  template:
    metadata:
      labels:
        app.kubernetes.io/name: affordd-replica
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
      terminationGracePeriodSeconds: 30
      containers:
        - name: affordd
          image: affordd:latest
          args:
            - --listen=0.0.0.0:50051
            - --replica-of=affordd-writer:50051
            - --replica-token-file=/etc/affordd/replica-token
            - --db=/var/lib/affordd/copy.db
            - --metrics=0.0.0.0:9464
            - --tokens=/etc/affordd/tokens
            - --log-format=json
          ports:
            - name: grpc
              containerPort: 50051
            - name: metrics
              containerPort: 9464
          # NOT_SERVING until the writer's models, views and classifiers are loaded.
          readinessProbe:
            grpc:
              port: 50051
            periodSeconds: 2
          # Alive while it accepts connections, even while its writer is away.
          livenessProbe:
            tcpSocket:
              port: grpc
            initialDelaySeconds: 10
            periodSeconds: 10
          resources:
            requests:
              cpu: "1"
              memory: 1Gi
            limits:
              memory: 4Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: copies
              mountPath: /var/lib/affordd
            - name: tokens
              mountPath: /etc/affordd
              readOnly: true
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: copies
          emptyDir: {}
        - name: tokens
          secret:
            secretName: affordd-tokens
        - name: tmp
          emptyDir: {}
---
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: affordd-replica
spec:
  minAvailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: affordd-replica

# The workers: one `lagrangelab serve` process per pod (the pod is the worker; scale with
# replicas, hpa.yaml). A live session lives in the pod that created it; the Ingress's cookie
# affinity sends the browser back to it. A pod that dies loses no attempt (committed before
# the answer): the page rebuilds its session on another pod.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lagrangelab
  namespace: lagrangelab
  labels:
    app.kubernetes.io/name: lagrangelab
spec:
  replicas: 4
  revisionHistoryLimit: 3
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 25%
      maxUnavailable: 0  # a rollout never lowers the capacity of a class in progress
  selector:
    matchLabels:
      app.kubernetes.io/name: lagrangelab
  template:
    metadata:
      labels:
        app.kubernetes.io/name: lagrangelab
      annotations:
        # each pod is scraped on its own (the metrics are per process)
        prometheus.io/scrape: "true"
        prometheus.io/port: "8000"
        prometheus.io/path: /metrics
    spec:
      terminationGracePeriodSeconds: 20  # uvicorn's graceful shutdown; the rest is margin
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      topologySpreadConstraints:  # a node that goes down takes few sessions with it
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: lagrangelab
      containers:
        - name: lagrangelab
          # your build: pip install '.[postgres]' and `npm ci` (the pages' KaTeX, uPlot, MathLive)
          image: registry.example.edu/lagrangelab:0.1.0
          imagePullPolicy: IfNotPresent
          command: ["lagrangelab", "serve"]
          ports:
            - name: http
              containerPort: 8000
          envFrom:
            - configMapRef:
                name: lagrangelab
            - secretRef:
                name: lagrangelab
          env:
            - name: HOME
              value: /tmp
          readinessProbe:  # built-in derivations warm and the database reachable
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 3
          livenessProbe:  # the event loop answers; nothing else (never kill a busy pod)
            httpGet:
              path: /healthz
              port: http
            initialDelaySeconds: 10
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 6
          startupProbe:  # the first warm-up of an empty cache takes minutes (PUMA 560)
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 5
            failureThreshold: 60
          lifecycle:
            preStop:  # leave the Service's endpoints before SIGTERM (sleep: Kubernetes ≥ 1.30)
              sleep:
                seconds: 5
          resources:
            requests:
              cpu: "1"  # the session ticker holds one core (docs/deploy.md: sizing)
              memory: 1Gi
            limits:
              memory: 2Gi  # the checkers are bounded on their own (RLIMIT_AS 512 MB each)
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: cache
              mountPath: /cache
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: cache  # derivations and compiled kernels; rebuilt by a new pod's warm-up
          emptyDir:
            sizeLimit: 2Gi
        - name: tmp
          emptyDir:
            sizeLimit: 512Mi

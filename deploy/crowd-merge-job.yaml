# Merges the shards the Indexed Job wrote (see crowd-indexed-job.yaml).
# Every shard is named: a missing one fails the merge, naming it.
apiVersion: batch/v1
kind: Job
metadata:
  name: affcore-crowd-merge
  labels: { app.kubernetes.io/name: affcore, app.kubernetes.io/component: crowd-merge }
spec:
  backoffLimit: 1
  activeDeadlineSeconds: 1800
  ttlSecondsAfterFinished: 86400
  template:
    metadata:
      labels: { app.kubernetes.io/name: affcore, app.kubernetes.io/component: crowd-merge }
    spec:
      restartPolicy: Never
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 65532
        runAsGroup: 65532
        fsGroup: 65532
        seccompProfile: { type: RuntimeDefault }
      containers:
        - name: merge
          image: affcore:0.1.0
          imagePullPolicy: IfNotPresent
          command: ["/usr/local/bin/affcore"]
          args:
            - merge
            - --out=/runs/merged
            - /runs/shard-0
            - /runs/shard-1
            - /runs/shard-2
            - /runs/shard-3
            - /runs/shard-4
            - /runs/shard-5
            - /runs/shard-6
            - /runs/shard-7
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: { drop: [ALL] }
          resources:
            requests: { cpu: "1", memory: 2Gi }
            limits: { cpu: "1", memory: 2Gi }
          volumeMounts:
            - { name: runs, mountPath: /runs }
            - { name: tmp, mountPath: /tmp }
      volumes:
        - name: runs
          persistentVolumeClaim: { claimName: affcore-runs }
        - name: tmp
          emptyDir: { sizeLimit: 1Gi }

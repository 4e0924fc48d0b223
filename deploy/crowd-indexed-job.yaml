# A crowd run fanned out as a Kubernetes Indexed Job: pod I plays shard I
# of 8 into a shared volume; the merge Job combines them afterwards.
#
#   kubectl apply -f deploy/crowd-indexed-job.yaml
#   deploy/k8s-wait.sh affcore-crowd 2h        # ends when the Job completes or fails
#   kubectl apply -f deploy/crowd-merge-job.yaml
#   deploy/k8s-wait.sh affcore-crowd-merge 30m
#
# The pods pass the "restricted" Pod Security Standard (non-root, no
# privilege escalation, every capability dropped, the runtime's seccomp
# profile, a read-only root file system); .ci/k8s.sh checks it.
apiVersion: batch/v1
kind: Job
metadata:
  name: affcore-crowd
  labels: { app.kubernetes.io/name: affcore, app.kubernetes.io/component: crowd-shard }
spec:
  completions: 8
  parallelism: 8
  completionMode: Indexed
  backoffLimit: 2
  # A pod stopped by a disruption (preemption, a drained node) does not
  # count against backoffLimit: its replacement resumes the shard.
  podFailurePolicy:
    rules:
      - action: Ignore
        onPodConditions: [{ type: DisruptionTarget }]
  activeDeadlineSeconds: 7200     # the whole Job: two hours, as deploy/slurm-crowd.sh asks
  ttlSecondsAfterFinished: 86400  # the Job and its pods' logs kept a day
  template:
    metadata:
      labels: { app.kubernetes.io/name: affcore, app.kubernetes.io/component: crowd-shard }
    spec:
      restartPolicy: Never
      # affcore is the container's process (no shell): it gets the pod's
      # SIGTERM, stops at its next chunk and keeps the sessions it finished
      # in the shared volume; the replacement pod continues from them
      # (--resume).
      terminationGracePeriodSeconds: 60
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 65532
        runAsGroup: 65532
        fsGroup: 65532                  # the shared volume writable by that user
        seccompProfile: { type: RuntimeDefault }
      containers:
        - name: shard
          image: affcore:0.1.0          # deploy/Containerfile; name your registry's copy
          imagePullPolicy: IfNotPresent
          env:
            - name: SHARD
              valueFrom:
                fieldRef:
                  fieldPath: metadata.annotations['batch.kubernetes.io/job-completion-index']
          command: ["/usr/local/bin/affcore"]
          args:
            - run
            - /opt/affcore/scenarios/crowd.toml
            - --threads=4
            - --shard=$(SHARD)/8
            - --out=/runs/shard-$(SHARD)
            - --resume
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: { drop: [ALL] }
          # Limits equal to requests (the Guaranteed class); affcore reads
          # the container's memory.max and refuses a shard that would not
          # fit before anything runs.
          resources:
            requests: { cpu: "4", memory: 8Gi }
            limits: { cpu: "4", memory: 8Gi }
          volumeMounts:
            - { name: runs, mountPath: /runs }
            - { name: tmp, mountPath: /tmp }
      volumes:
        - name: runs
          persistentVolumeClaim: { claimName: affcore-runs }
        - name: tmp
          emptyDir: { sizeLimit: 1Gi }

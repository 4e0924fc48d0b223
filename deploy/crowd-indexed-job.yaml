# A crowd run fanned out as a Kubernetes Indexed Job: pod I plays shard I
# of 8 into a shared volume; the merge Job combines them afterwards.
#
#   kubectl apply -f deploy/crowd-indexed-job.yaml
#   kubectl wait --for=condition=complete job/affcore-crowd --timeout=2h
#   kubectl apply -f deploy/crowd-merge-job.yaml
apiVersion: batch/v1
kind: Job
metadata:
  name: affcore-crowd
spec:
  completions: 8
  parallelism: 8
  completionMode: Indexed
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      terminationGracePeriodSeconds: 60
      containers:
        - name: shard
          image: affcore:latest          # an image with the affcore binary and scenarios/
          # exec: affcore gets the SIGTERM that ends a pod (preemption, a
          # drained node), stops at its next chunk and keeps the sessions
          # it finished in the shared volume; the retried pod continues
          # from them (--resume).
          command: ["sh", "-c"]
          args:
            - >-
              exec affcore run /opt/affcore/scenarios/crowd.toml
              --threads 4
              --shard "$JOB_COMPLETION_INDEX/8"
              --out "/runs/shard-$JOB_COMPLETION_INDEX"
              --resume
          resources:
            requests: { cpu: "4", memory: 8Gi }
          volumeMounts:
            - { name: runs, mountPath: /runs }
      volumes:
        - name: runs
          persistentVolumeClaim: { claimName: affcore-runs }

# Merges the shards the Indexed Job wrote (see crowd-indexed-job.yaml).
apiVersion: batch/v1
kind: Job
metadata:
  name: affcore-crowd-merge
spec:
  backoffLimit: 1
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: affcore:latest
          command: ["sh", "-c", "affcore merge --out /runs/merged /runs/shard-*"]
          volumeMounts:
            - { name: runs, mountPath: /runs }
      volumes:
        - name: runs
          persistentVolumeClaim: { claimName: affcore-runs }

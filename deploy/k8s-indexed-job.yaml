# Generate one kennel dataset with a Kubernetes Indexed Job: pod k writes
# shard k/N (JOB_COMPLETION_INDEX) into a shared volume. When the Job has
# completed, run `kennel index /data/kennel-out` once (e.g. a follow-up Job).
# Keep `completions` and `parallelism`-independent N in step: N = completions.
apiVersion: batch/v1
kind: Job
metadata:
  name: kennel-generate
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimit: 32
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: kennel
          image: registry.example.org/kennel:0.1.0   # an image with the kennel binary on PATH
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec kennel generate --out /data/kennel-out
              --shard "${JOB_COMPLETION_INDEX}/16" --resume --threads 8
          env:
            # mimalloc keeps freed buffers for the next frame (README, Performance)
            - {name: MIMALLOC_PURGE_DELAY, value: "-1"}
          resources:
            requests: {cpu: "8", memory: 16Gi}
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: kennel-data}   # ReadWriteMany, shared by all pods

# Generate one kennel dataset with a Kubernetes Indexed Job: pod k writes
# shard k/N (JOB_COMPLETION_INDEX, 0-based) into a shared volume. N in
# `--shard .../6` must equal `completions`; `parallelism` may be smaller.
# Shards are whole sequences, so N beyond the config's `dataset.sequences`
# (6 in the default config) only adds idle pods. The last shard to finish
# indexes the dataset; otherwise run `kennel index /data/kennel-out` once
# (e.g. a follow-up Job). The config comes from the ConfigMap `kennel-config`
# (kubectl create configmap kennel-config --from-file=config.toml=my.toml);
# drop the volume and `--config` for the embedded default.
apiVersion: batch/v1
kind: Job
metadata:
  name: kennel-generate
spec:
  completionMode: Indexed
  completions: 6
  parallelism: 6
  backoffLimit: 12
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: kennel
          image: registry.example.org/kennel:0.1.0   # an image with the kennel binary on PATH
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec kennel generate --config /etc/kennel/config.toml
              --out /data/kennel-out
              --shard "${JOB_COMPLETION_INDEX}/6" --resume --threads 8
          env:
            # mimalloc keeps freed buffers for the next frame (README, Performance)
            - {name: MIMALLOC_PURGE_DELAY, value: "-1"}
          resources:
            requests: {cpu: "8", memory: 16Gi}
          volumeMounts:
            - {name: data, mountPath: /data}
            - {name: config, mountPath: /etc/kennel, readOnly: true}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: kennel-data}   # ReadWriteMany, shared by all pods
        - name: config
          configMap: {name: kennel-config}

# A boomsim parameter sweep as a Kubernetes Indexed Job: each pod runs one
# shard (`--shard env` reads JOB_COMPLETION_INDEX, and the number of shards
# from BOOMSIM_SHARD_COUNT, which must equal `completions`: Kubernetes does
# not export it), all writing into one shared volume; no two shards write
# the same file (case-NNNNN.mcap per case, summary-shard-I-of-N.csv and
# sweep-shard-I-of-N.json per shard).
#
#   kubectl apply -f deploy/k8s/sweep-indexed-job.yaml
#   kubectl wait --for=condition=complete job/boomsim-sweep --timeout=2h
#   # then, from a pod with the volume mounted:
#   boomsim sweep merge /sweep     # -> /sweep/summary.csv, names missing and failed cases
#
# A pod that fails is retried for its index (backoffLimitPerIndex); a shard
# that never finished leaves no summary and the merge names its cases.
# Replace the image (one with boomsim on PATH and the config files) and the
# claim with yours.
apiVersion: batch/v1
kind: Job
metadata:
  name: boomsim-sweep
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: sweep
          image: registry.example.org/boomsim:latest
          env:
            - name: BOOMSIM_SHARD_COUNT
              value: "16" # = completions
            - name: RAYON_NUM_THREADS
              value: "4"
          command:
            - boomsim
            - sweep
            - --config
            - /opt/boomsim/config/paper-ex1-nu100.toml
            - --vary
            - deployment.speed=0.5:3.0:64
            - --vary
            - solver.elements=6:24:4
            - --out
            - /sweep
            - --shard
            - env
          resources:
            requests:
              cpu: "4"
              memory: 2Gi
          volumeMounts:
            - name: sweep
              mountPath: /sweep
      volumes:
        - name: sweep
          persistentVolumeClaim:
            claimName: boomsim-sweep # ReadWriteMany, shared by all pods

# A sweep of specs sharded over an Indexed Job: pod I of N runs `evtorque batch --shard I/N`
# on the shared input and writes its own output file.
apiVersion: batch/v1
kind: Job
metadata:
  name: evtorque-batch
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: batch
          image: evtorque:latest
          command: ["sh", "-c", "evtorque batch /data/specs.jsonl --jobs 2 --shard ${JOB_COMPLETION_INDEX}/4 --out /data/out-${JOB_COMPLETION_INDEX}.jsonl"]
          volumeMounts: [{name: data, mountPath: /data}]
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: evtorque-batch-data}

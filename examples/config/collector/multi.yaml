# TorchRL's MultiSyncCollector: `workers` processes, each a Collector over num_envs
# environments of its own (seeds seed + i*num_envs + j, its own Δt samplers), collect_chunk
# steps of each per batch; the batch is all workers' steps. docs/scale-out.md
kind: multi
workers: 2
sync_every: 1            # collector batches between weight syncs (1: the learner's weights at every batch)

# One TorchRL Collector in the training process: num_envs environments (a SerialEnv, or a
# natively batched PDE env), collect_chunk steps of each per batch when num_envs > 1.
kind: single
workers: 1

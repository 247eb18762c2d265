# TorchRL's RayCollector (sync): `workers` Ray actors, each a Collector over num_envs
# environments of its own, as collector=multi. Without ray_address a local Ray is started
# for the run (num_cpus) and shut down after it. Needs: pip install "torchrl_tawm[ray]".
kind: ray
workers: 2
sync_every: 1            # collector batches between weight syncs (1: the learner's weights at every batch)
ray_address: null        # an existing cluster, e.g. ray://head:10001 or auto; null: a local Ray
num_cpus: null           # CPUs of the local Ray; null: Ray's count of the machine
cpus_per_worker: 1       # Ray CPUs each worker actor reserves

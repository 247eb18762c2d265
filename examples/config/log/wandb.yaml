backend: wandb
project: torchrl_tawm
mode: offline            # no network here: runs are synced later with `wandb sync`

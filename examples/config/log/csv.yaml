backend: csv             # csv | tensorboard | wandb | null
project: torchrl_tawm
mode: offline            # wandb mode

backend: tensorboard
project: torchrl_tawm
mode: offline

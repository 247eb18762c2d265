backend: null
project: torchrl_tawm
mode: offline
